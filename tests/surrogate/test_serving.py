"""The torch-free serving path against torch's own forward pass of the same weights.

Oracle: for every member, a ``torch.nn.Sequential`` built by :func:`build_mlp` (the
training network) loaded with the saved weights and run in float64 on explicitly scaled
inputs; the ensemble mean is the mean of those.  The serving pass (numpy, float32,
scalers folded into the weights, members batched, threads over chunks) must agree to
1e-5 of the output scale — the largest |output| — on the shipped models, on random
inputs over the whole training box, for all outputs and for the peak outputs alone.
"""
from pathlib import Path

import numpy as np
import pytest
import torch

from surrogate.model_io import load_model
from surrogate.network import EnsembleForward, build_mlp

MODELS = Path(__file__).resolve().parents[2] / "surrogate" / "models"
#: The issue's bar: max |serving − torch| ≤ 1e-5 of the output scale.
PARITY = 1e-5


def _torch_members(layers_list, net_config, scaling, x):
    """Every member's outputs (K, n, O) by torch in float64 (the independent reference)."""
    out = []
    xs = torch.from_numpy(scaling.scale_x(x))
    for layers in layers_list:
        net = build_mlp(net_config).double()
        lin = [m for m in net if isinstance(m, torch.nn.Linear)]
        assert len(lin) == len(layers)
        with torch.no_grad():
            for m, (w, b) in zip(lin, layers):
                m.weight.copy_(torch.from_numpy(np.asarray(w, np.float64).T))
                m.bias.copy_(torch.from_numpy(np.asarray(b, np.float64)))
            out.append(scaling.unscale_y(net(xs).numpy()))
    return np.stack(out)


def _box_inputs(model, n, seed):
    lo, hi = model.training_range
    return lo + (hi - lo) * np.random.default_rng(seed).uniform(size=(n, lo.size))


@pytest.mark.parametrize("vehicle", ["passenger", "freight"])
def test_serving_forward_matches_torch_on_the_shipped_model(vehicle):
    model = load_model(MODELS / vehicle, vehicle=vehicle)
    x = _box_inputs(model, 5000, seed=3)
    ref = _torch_members(model.members, model.net_config, model.scaling, x)
    scale = np.abs(ref).max()
    got = model.predict_members(x, warn=False)
    ns = model.n_sections
    members = np.concatenate([got["peak_stress_mpa"], got["equivalent_stress_mpa"]], axis=2)
    assert members.dtype == np.float32
    err_members = np.abs(members - ref).max() / scale
    mean = model.predict(x, warn=False)
    mean_all = np.concatenate([mean["peak_stress_mpa"], mean["equivalent_stress_mpa"]], axis=1)
    err_mean = np.abs(mean_all - ref.mean(axis=0)).max() / scale
    # only the peak outputs (what the peak cycle definition needs): the same numbers
    fast = model.predict_fast(x, targets=("peak_stress_mpa",), warn=False)
    assert set(fast) == {"peak_stress_mpa"}
    if not model.has_student:
        np.testing.assert_allclose(fast["peak_stress_mpa"], mean["peak_stress_mpa"],
                                   rtol=0, atol=PARITY * scale)
    assert err_members <= PARITY and err_mean <= PARITY, (err_members, err_mean)
    assert 0 < err_mean  # float32 against float64: the two passes are really independent
    iv = model.predict_interval(x[:50], warn=False)["peak_stress_mpa"]
    np.testing.assert_allclose(iv["members"], ref[:, :50, :ns], rtol=0, atol=PARITY * scale)


def test_student_forward_matches_torch(trained):
    """The distilled student is served by the same numpy pass: parity with torch."""
    model = trained.model
    assert model.has_student
    x = _box_inputs(model, 3000, seed=4)
    ref = _torch_members([model.student], model.net_config, model.scaling, x)[0]
    got = model.predict_fast(x, warn=False)
    got = np.concatenate([got["peak_stress_mpa"], got["equivalent_stress_mpa"]], axis=1)
    assert np.abs(got - ref).max() <= PARITY * np.abs(ref).max()


@pytest.mark.parametrize("chunk", [1, 7, 256, 10_000])
def test_chunking_and_threads_do_not_change_the_answer(chunk):
    """The chunks are shared out over threads: any chunk size gives the same numbers."""
    model = load_model(MODELS / "freight", vehicle="freight")
    x = _box_inputs(model, 1500, seed=5)
    want = model._forward.members(x)
    fwd = EnsembleForward(model.members, model.net_config.activation, model.scaling, chunk=chunk)
    tol = 1e-6 * np.abs(want).max()  # a few float32 ulps: the sums run in another order
    np.testing.assert_allclose(fwd.members(x), want, rtol=0, atol=tol)
    np.testing.assert_allclose(fwd.mean(x), want.mean(axis=0), rtol=0, atol=tol)


def test_serving_works_in_a_forked_child():
    """A process forked after the thread pool started (e.g. a worker) gets its own pool."""
    import multiprocessing as mp

    model = load_model(MODELS / "freight", vehicle="freight")
    x = _box_inputs(model, 3000, seed=6)
    want = model.predict(x, warn=False)["peak_stress_mpa"]
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(_predict_in_child, (x,)).get(timeout=120)
    np.testing.assert_array_equal(got, want)


def _predict_in_child(x):
    return load_model(MODELS / "freight", vehicle="freight").predict(x, warn=False)["peak_stress_mpa"]


def test_interval_on_chosen_sections_is_those_columns_of_the_full_interval():
    """predict_interval(sections=[...]) (what frog life's interval runs use) gives the
    same members, mean, std and calibrated bounds as the full prediction's columns, to
    float32 rounding of the last layer (the reference: the full prediction)."""
    from highfidelity.params import ParameterError

    model = load_model(MODELS / "passenger")
    x = _box_inputs(model, 300, 3)
    full = model.predict_interval(x, targets=("peak_stress_mpa",), warn=False)["peak_stress_mpa"]
    pick = [40, 3, 22]
    part = model.predict_interval(x, targets=("peak_stress_mpa",), sections=pick,
                                  warn=False)["peak_stress_mpa"]
    scale = float(np.abs(full["mean"]).max())
    for key in ("mean", "std", "low", "high", "members_low", "members_high"):
        np.testing.assert_allclose(part[key], full[key][:, pick], rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(part["members"], full["members"][:, :, pick], rtol=0, atol=1e-6 * scale)
    with pytest.raises(ParameterError, match="section indices"):
        model.predict_interval(x, sections=[model.n_sections])
