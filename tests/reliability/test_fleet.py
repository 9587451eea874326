"""Fleets (issue 20): a traffic of any number of vehicle types, each with its own
surrogate; the shipped default answer unchanged."""
from __future__ import annotations

import json

import numpy as np
import pytest

from highfidelity.params import ParameterError
from highfidelity.vehicle.presets import vehicle_digest
from reliability.distributions import InputDistribution
from reliability.engine import run_life_analysis
from reliability.life import life_query, select_vehicles
from reliability.sampling import UnitStream
from reliability.sn import LifeSettings, TrafficMix, cycles_to_failure

from ..test_robustness_files import tiny_model

FLEET = "crh2=640,c70=750,c70-empty=750"
SECTIONS = np.round(np.linspace(0.0, 3.0, 12), 4)


def _field(scale: float, tilt: float):
    """A smooth stress field (MPa) of the standardised inputs of one vehicle."""
    def predict(x, dist):
        z = (x - dist.means) / dist.sds
        s = SECTIONS / SECTIONS.max()
        return (scale + 6 * z[:, :1] * s + 4 * z[:, 1:2] * (1 - s) + tilt * s
                + 2 * np.tanh(z[:, 2:3] + z[:, 6:7] * s))
    return predict


def test_traffic_of_three_vehicle_types():
    tm = TrafficMix.parse(FLEET)
    assert tm.vehicles == ("crh2", "c70", "c70-empty")
    assert tm.gross_tonnes == pytest.approx((54.95, 94.0, 23.8))
    assert tm.shares["c70-empty"] == pytest.approx(750 / 2140)
    d = tm.to_dict()
    assert d["c70-empty"]["vehicle_sha256"] == vehicle_digest(tm.definition("c70-empty"))
    assert select_vehicles("freight", TrafficMix.parse("passenger=640,freight=1500")) == ("freight",)
    assert select_vehicles("c70", TrafficMix.parse("passenger=640,freight=1500")) == ("freight",)
    for bad, fragment in (("crh2=640,passenger=3", "same vehicle definition"),
                          ("crh2=640,crh2=3", "given twice"),
                          ("tram=3", "unknown vehicle 'tram'"),
                          ("c70-empty=-1", "traffic.c70-empty: -1 is out of range")):
        with pytest.raises(ParameterError) as exc:
            TrafficMix.parse(bad)
        assert fragment in str(exc.value) and "\n" not in str(exc.value)
    # the Python form: a mapping is the same traffic; an unknown entry is the traffic's
    assert TrafficMix.parse({"crh2": 640, "c70": 750, "c70-empty": 750}) == tm
    with pytest.raises(ParameterError, match=r"^traffic: unknown vehicle 'c7O' \(did you mean 'c70'"):
        TrafficMix.parse({"crh2": 640, "c7O": 1})
    with pytest.raises(ParameterError, match=r"^traffic: unknown vehicle 'c7O'"):
        TrafficMix.parse("crh2=640,c7O=1")


def test_mix_of_three_vehicles_is_the_damage_sum():
    """Reference: an independent computation of Miner's sum on the same samples — per
    sample and section, D = Σ_v share_v · n / N_v(S_v) with N from the S–N curve
    (:func:`reliability.sn.cycles_to_failure`, not the engine's damage index); the rail's
    life per sample 1 / max over the sections; its quantiles by numpy.  The engine's
    histogram resolves lg life to 0.001 decade (0.23 %)."""
    st = LifeSettings()
    tm = TrafficMix.parse(FLEET)
    dists = {v: InputDistribution.for_vehicle(tm.definition(v)) for v in tm.vehicles}
    fields = {"crh2": _field(55.0, 8.0), "c70": _field(62.0, -4.0), "c70-empty": _field(48.0, 12.0)}
    preds = {v: (lambda x, v=v: fields[v](x, dists[v])) for v in tm.vehicles}
    n, seed = 30_000, 17
    res = run_life_analysis(preds, dists, st, samples=n, seed=seed, traffic=tm, sections_m=SECTIONS)
    u = UnitStream(21, seed=seed).take(n)  # the engine's stream: one batch, 7 columns each
    stress = {v: preds[v](dists[v].ppf(u[:, 7 * k:7 * k + 7])) for k, v in enumerate(tm.vehicles)}
    for li, lv in enumerate(res.levels):
        dmg = sum(tm.shares[v] * st.passage_cycle_count / cycles_to_failure(stress[v], lv, st)
                  for v in tm.vehicles)
        rail = 1.0 / dmg.max(axis=1)
        np.testing.assert_allclose(res.rail_life_quantiles[li],
                                   np.quantile(rail, res.quantile_probs), rtol=3e-3)
        section = 1.0 / dmg
        crit = int(np.argmin(np.median(section, axis=0)))
        assert int(res.critical_section[li]) == crit
        np.testing.assert_allclose(res.life_quantiles[li, crit],
                                   np.quantile(section[:, crit], res.quantile_probs), rtol=3e-3)
        np.testing.assert_allclose(res.mean_damage_per_passage[li], dmg.mean(axis=0), rtol=2e-3)
        # years: the mix's passages per year are the three types' together
        np.testing.assert_allclose(res.to_years(res.rail_life_quantiles[li]),
                                   np.quantile(rail, res.quantile_probs) / (365 * 2140), rtol=3e-3)


def _models(sections=SECTIONS):
    return {v: tiny_model(v, sections=list(sections), stress_mpa=s, seed=k)
            for k, (v, s) in enumerate((("crh2", 70.0), ("c70", 80.0), ("c70-empty", 60.0)))}


def test_life_query_of_a_fleet_uses_each_vehicles_own_model():
    """The fleet's answer through life_query (three surrogates given as a mapping) equals
    the engine run on the same predictors and seed, bit for bit; the JSON names every
    vehicle with its digest."""
    models = _models()
    res, main = life_query("mix", models=models, traffic=FLEET, samples=5000, seed=3,
                           interval_samples=0)
    assert main.vehicles == ("crh2", "c70", "c70-empty")
    for v, m in models.items():
        assert res["models"][v]["vehicle_sha256"] == m.vehicle_sha256
        assert res["traffic"][v]["vehicle_sha256"] == m.vehicle_sha256
    tm = TrafficMix.parse(FLEET)
    dists = {v: InputDistribution.from_law(models[v].input_law) for v in tm.vehicles}
    preds = {v: (lambda x, m=models[v]: m.predict_fast(x, targets=("peak_stress_mpa",), warn=False))
             for v in tm.vehicles}
    ref = run_life_analysis(preds, dists, LifeSettings(), samples=5000, seed=3, traffic=tm,
                            sections_m=SECTIONS)
    np.testing.assert_array_equal(main.life_quantiles, ref.life_quantiles)
    np.testing.assert_array_equal(main.rail_life_quantiles, ref.rail_life_quantiles)
    # one vehicle of the fleet alone, by its alias or its name
    one, _ = life_query("c70-empty", models=models, traffic=FLEET, samples=2000, seed=3,
                        interval_samples=0)
    assert one["vehicles"] == ["c70-empty"] and list(one["traffic"]) == ["c70-empty"]


def test_a_model_for_another_vehicle_definition_is_refused(tmp_path):
    from surrogate.model_io import save_model

    models = _models()
    models["c70-empty"] = models["c70"]
    with pytest.raises(ParameterError) as exc:
        life_query("mix", models=models, traffic=FLEET, samples=2000, interval_samples=0)
    msg = str(exc.value)
    assert "made for vehicle 'c70'" in msg and "asked about 'c70-empty'" in msg and "\n" not in msg
    save_model(_models()["c70"], tmp_path / "c70")
    with pytest.raises(ParameterError, match="asked about 'c70-empty'"):
        life_query("mix", models={"c70-empty": tmp_path / "c70"}, traffic=FLEET, samples=2000)
    with pytest.raises(ParameterError, match="ships no model.*--model-dir c70-empty=DIR"):
        life_query("mix", traffic=FLEET, samples=2000)
    with pytest.raises(ParameterError, match="--model-dir: tram is not a vehicle of the query"):
        life_query("mix", models={"tram": tmp_path}, traffic=FLEET, samples=2000)


def test_frog_life_fleet_on_the_command_line(tmp_path, capsys):
    from reliability.cli import main
    from surrogate.model_io import load_model, save_model
    from surrogate.shipped import default_model_dir

    shipped = load_model(default_model_dir("crh2")).sections_m  # a mix needs equal sections
    with pytest.raises(ParameterError, match="other output sections"):
        life_query("mix", traffic=FLEET, models={"c70-empty": _models()["c70-empty"]}, samples=2000)
    save_model(_models(shipped)["c70-empty"], tmp_path / "empty")
    save_model(_models(shipped)["c70"], tmp_path / "loaded")
    args = ["life", "--traffic", FLEET, "--samples", "2000", "--json"]
    assert main([*args, "--model", f"c70-empty={tmp_path / 'empty'}"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vehicles"] == ["crh2", "c70", "c70-empty"]
    assert out["models"]["c70-empty"]["path"] == str(tmp_path / "empty")
    assert out["models"]["crh2"]["vehicle"] == "crh2"   # the shipped model of crh2
    assert main([*args, "--model", f"c70-empty={tmp_path / 'loaded'}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("frog: error: model ") and "another vehicle definition" in err
    assert len(err.splitlines()) == 1


#: ``frog life --json`` with every default (2e5 samples, seed 0, the default traffic and
#: the shipped models); re-pinned with the solver-0.5.0 models (issue 20 pinned it across
#: the vehicles-as-data change, bit for bit).
DEFAULT_ANSWER = {  # solver 0.5.0 models (the IMEX step alone at 2.5e-5 s, plate pad per baseplate)
    "99": {"life_years_quantiles": [38.027525190301596, 51.62852639115614, 67.95913422374622, 122.3193607949797],
           "expected_life_years": 113.42182323904885, "min_life_passages": 16973191.59288155,
           "predictive_p50": [119.97636624244701, 124.13865194592049],
           "members_p50": [121.62142839753743, 122.31312514425728]},
    "99.9": {"life_years_quantiles": [17.213932380475665, 23.37070208364818, 30.76308372182973, 55.37034542770589],
           "expected_life_years": 51.34269416525671, "min_life_passages": 7683260.241064449,
           "predictive_p50": [54.309741310207166, 56.19388455353572],
           "members_p50": [55.054412138973795, 55.36752273363503]},
    "99.99": {"life_years_quantiles": [8.927509936169848, 12.120541109112292, 15.954386802713287, 28.716233923148582],
           "expected_life_years": 26.62740866984824, "min_life_passages": 3984701.4980772357,
           "predictive_p50": [28.166182163444223, 29.143338756963853],
           "members_p50": [28.55238422791441, 28.714770014216715]},
}


def test_the_shipped_default_answer_is_unchanged():
    """Regression anchor (not a physics reference): the default life query of the shipped
    models — 640 passenger + 1500 freight a day — gives the numbers it gave before vehicles
    became data (pinned from that tree's ``frog life --json``): every printed digit
    (``{:.3g}``) exactly, the JSON values to 1e-9 (on this machine they are bit-identical;
    another CPU may round the float32 network's last bit differently)."""
    res, _ = life_query()
    assert res["vehicles"] == ["passenger", "freight"]
    assert res["out_of_training_range_samples"] == {"passenger": 98, "freight": 87}
    for lv, pin in DEFAULT_ANSWER.items():
        d = res["levels"][lv]
        assert d["critical_section_m"] == 1.1
        got = list(d["life_years_quantiles"].values())
        assert [f"{v:.3g}" for v in got] == [f"{v:.3g}" for v in pin["life_years_quantiles"]]
        np.testing.assert_allclose(got, pin["life_years_quantiles"], rtol=1e-9)
        for key, want in (("expected_life_years", pin["expected_life_years"]),
                          ("min_life_passages", pin["min_life_passages"])):
            assert d[key] == pytest.approx(want, rel=1e-9)
        np.testing.assert_allclose(d["predictive_interval_life_years"]["p50"], pin["predictive_p50"], rtol=1e-9)
        np.testing.assert_allclose(d["surrogate_interval_life_years"]["p50"], pin["members_p50"], rtol=1e-9)
