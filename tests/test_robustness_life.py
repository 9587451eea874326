"""The life engine at its extremes: memory independent of the sample count (up to 1e8
samples), and samples beyond the surrogate's training range counted and reported.

* Streaming: the engine's peak traced memory (tracemalloc sees numpy's buffers) must
  not grow with the number of samples at a fixed batch size — the reference is the peak
  of a run 8× smaller.  In the slow tier, 1e8 samples × 40 sections run in a fresh
  process whose peak RSS must stay within 300 MB of its RSS after a warm-up run; holding
  the float32 stresses alone would take 16 GB, the float64 inputs 5.6 GB.
  (``tests/reliability/test_engine.py::test_bounded_memory_two_million_samples`` bounds
  the absolute peak of 2e6 samples.)
* Out of the training range: a tiny real surrogate (``SurrogateModel``, saved and loaded
  with ``surrogate.model_io``) whose training box is narrower than the ±4σ input law.
  The reference is the truncated-normal probability mass outside the box,
  ``p = 1 − Π_i P(a_i ≤ Z ≤ b_i | |Z| ≤ 4)`` (the 7 inputs are independent); the count
  ``life_query`` reports must be within 5 binomial standard deviations of ``n p``, and
  exactly 0 when the box covers the law's support.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import tracemalloc

import numpy as np
import pytest
from scipy.special import ndtr

from highfidelity.vehicle.case import nominal_inputs
from highfidelity.inputs import INPUT_NAMES, RANDOM_INPUTS, TRUNCATION_SIGMA
from reliability.cli import main
from reliability.distributions import InputDistribution
from reliability.engine import run_life_analysis
from reliability.life import life_query
from reliability.sn import LifeSettings, TrafficMix

from .test_robustness_files import tiny_model

P = InputDistribution.for_vehicle("passenger")
V0 = float(P.means[0])
W = np.linspace(0.2, 0.6, 40, dtype=np.float32)


def cheap_predict(x):
    """40 sections, stress linear in the speed (MPa), float32 like the surrogate."""
    return np.float32(160.0) + (x[:, :1].astype(np.float32) - np.float32(V0)) * W


def _peak_traced(n: int, batch: int) -> tuple[int, object]:
    tracemalloc.start()
    try:
        r = run_life_analysis(cheap_predict, P, LifeSettings(), samples=n, batch_size=batch, seed=1)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, r


def test_peak_memory_independent_of_sample_count():
    run_life_analysis(cheap_predict, P, LifeSettings(), samples=1000, seed=0)  # compile, warm caches
    batch = 1 << 14
    small, r1 = _peak_traced(1 << 16, batch)
    large, r8 = _peak_traced(1 << 19, batch)
    assert r1.samples == 1 << 16 and r8.samples == 1 << 19 and r8.n_sections == 40
    assert large < 1.1 * small + 1e6, (small, large)
    # and far below what holding the stresses of all samples would take
    assert large < (1 << 19) * 40 * 4


_RSS_SCRIPT = textwrap.dedent("""
    import json, resource, sys, time
    import numpy as np
    from reliability.distributions import InputDistribution
    from reliability.engine import run_life_analysis
    from reliability.sn import LifeSettings
    P = InputDistribution.for_vehicle("passenger")
    V0 = float(P.means[0])
    W = np.linspace(0.2, 0.6, 40, dtype=np.float32)
    def predict(x):
        return np.float32(160.0) + (x[:, :1].astype(np.float32) - np.float32(V0)) * W
    run_life_analysis(predict, P, LifeSettings(), samples=200_000, seed=0)
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    r = run_life_analysis(predict, P, LifeSettings(), samples=int(sys.argv[1]), seed=0)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"base_kb": base, "peak_kb": peak, "samples": r.samples,
                      "wall_s": time.perf_counter() - t,
                      "q": r.life_quantiles.tolist()}))
""")


@pytest.mark.slow
def test_1e8_samples_stream_in_bounded_memory():
    n = 100_000_000
    out = subprocess.run([sys.executable, "-c", _RSS_SCRIPT, str(n)], capture_output=True, text=True,
                         timeout=1800, check=True)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["samples"] == n
    growth_mb = (res["peak_kb"] - res["base_kb"]) / 1024
    assert growth_mb < 300, res
    assert np.all(np.isfinite(np.asarray(res["q"], dtype=float)))


# ------------------------------------------------------ out of training range --
def _truncated_mass(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """P(a ≤ Z ≤ b | |Z| ≤ T) for a standard normal Z truncated at ±T."""
    t = TRUNCATION_SIGMA
    a, b = np.clip(a, -t, t), np.clip(b, -t, t)
    return (ndtr(b) - ndtr(a)) / (ndtr(t) - ndtr(-t))


def _model_dir(tmp_path, z_lo, z_hi, vehicle="freight"):
    from surrogate.model_io import save_model

    mean = np.array([nominal_inputs(vehicle)[n] for n in INPUT_NAMES])
    sd = np.array([r.cov for r in RANDOM_INPUTS]) * mean
    model = tiny_model(vehicle, lo=mean + np.asarray(z_lo) * sd, hi=mean + np.asarray(z_hi) * sd)
    root = tmp_path / "models"
    save_model(model, root / vehicle)
    return root


@pytest.mark.parametrize("z_lo,z_hi", [
    ([-2.0] * 7, [2.0] * 7),                       # every input clipped at ±2σ
    ([-4.0] * 7, [1.0] + [4.0] * 6),              # only the speed, one-sided, above +1σ
], ids=["all-2sigma", "speed-above-1sigma"])
def test_out_of_range_samples_counted(tmp_path, z_lo, z_hi):
    n = 20_000
    # widen the ±4σ bounds by a hair: a sample exactly on the law's bound is inside
    z_lo = [z - 1e-9 if z == -4.0 else z for z in z_lo]
    z_hi = [z + 1e-9 if z == 4.0 else z for z in z_hi]
    root = _model_dir(tmp_path, z_lo, z_hi)
    p_out = 1.0 - float(np.prod(_truncated_mass(np.array(z_lo), np.array(z_hi))))
    result, _ = life_query("freight", model_dir=root, samples=n, traffic="freight=1500", seed=3,
                           interval_samples=0)
    count = result["out_of_training_range_samples"]["freight"]
    sd = np.sqrt(n * p_out * (1 - p_out))
    assert abs(count - n * p_out) < 5 * sd, (count, n * p_out, sd)


def test_no_sample_out_of_range_when_the_box_covers_the_law(tmp_path):
    eps = 1e-9
    root = _model_dir(tmp_path, [-4.0 - eps] * 7, [4.0 + eps] * 7)
    result, _ = life_query("freight", model_dir=root, samples=5000, traffic="freight=1500", seed=3)
    assert result["out_of_training_range_samples"] == {"freight": 0}


def test_frog_life_reports_out_of_range_samples(tmp_path, capsys):
    """``frog life`` prints the count as a note and puts it in its JSON."""
    root = _model_dir(tmp_path, [-2.0] * 7, [2.0] * 7)
    argv = ["life", "--vehicle", "freight", "--model", str(root), "--samples", "5000",
            "--traffic", "freight=1500", "--seed", "1"]
    capsys.readouterr()
    assert main(argv + ["--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    n_out = js["out_of_training_range_samples"]["freight"]
    assert 0 < n_out < 5000
    assert main(argv) == 0
    assert (f"note: {n_out} of 5,000 samples ({100 * n_out / 5000:.2g} %) lay outside the box "
            "the surrogate was trained on") in capsys.readouterr().out


def test_engine_rejects_a_predictor_that_returns_nan():
    """The engine never turns a NaN stress into a life (the surrogate refuses NaN inputs,
    tests/surrogate/test_model_io.py; a predictor returning NaN is refused here)."""
    from highfidelity.params import ParameterError

    def bad(x):
        s = cheap_predict(x)
        s[0, 0] = np.nan
        return s

    with pytest.raises(ParameterError, match="NaN"):
        run_life_analysis(bad, P, LifeSettings(), samples=2000, seed=0)
    with pytest.raises(ParameterError, match="traffic"):
        run_life_analysis({"passenger": cheap_predict, "freight": cheap_predict},
                          {"passenger": P, "freight": P}, LifeSettings(), samples=2000, seed=0)
    assert TrafficMix.parse("passenger=1").total_per_day == 1.0
