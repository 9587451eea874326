"""`frog report`: the page renders, every figure is in it, every number on it is its JSON's.

Fixtures (fast and independent of the shipped data):

* surrogates for both vehicles fitted in milliseconds to a known analytic stress field —
  one tanh hidden layer with seeded random weights and a least-squares output layer per
  member (a random-feature network in the real model format, saved and loaded through
  :mod:`surrogate.model_io`);
* the nominal passages from the real solver with a shortened run (``tests.passages.SHORT``:
  45 ms from 0.5 m before the point-rail tip);
* a validation document from :func:`reliability.validate.compare` of those surrogates
  against the analytic field at spot-check cases (the field plays the solver).

References: the page's numbers are checked against ``report.json`` by their JSON pointers;
the embedded images against the PNG files byte for byte; the life numbers against an
independent ``frog life`` query (:func:`reliability.life.life_query`, same seed and
samples); the Sobol' indices of the critical-section life against the analytic field, in
which only speed and car-body mass act on the critical section.
"""
import base64
import json
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from highfidelity.runs.dataset import load_dataset, write_dataset
from highfidelity.inputs import INPUT_NAMES
from reliability.distributions import InputDistribution
from reliability.life import life_query
from reliability.report import REPORT_TARGET_YEARS, build_report, resolve_pointer
from reliability.validate import compare, spot_check_cases, summarize

from ..passages import SHORT

SECTIONS = np.round(np.arange(0.0, 6.0 + 1e-9, 0.15), 6)  # the solver's history sections
X_CRIT = {"passenger": 0.75, "freight": 0.45}
FAST = dict(samples=2000, interval_samples=1000, box_samples=400, sobol_samples=128)


def field(vehicle: str, x: np.ndarray) -> np.ndarray:
    """Analytic 'peak stress' (n, ns), MPa: a bump at the vehicle's critical section whose
    height depends on speed and car-body mass only; elsewhere also on the other inputs."""
    d = InputDistribution.for_vehicle(vehicle)
    z = (np.asarray(x) - d.means) / d.sds
    g = np.exp(-((SECTIONS - X_CRIT[vehicle]) / 0.2) ** 2)            # 1 at x_crit, ~0 far away
    height = 75.0 * (1 + 0.06 * z[:, :1] + 0.12 * z[:, 1:2])
    rest = 35.0 * (1 + 0.05 * z[:, 2:3] - 0.04 * z[:, 6:7] + 0.03 * z[:, 3:4])
    return height * g + rest * (1 - g)


def fit_random_feature_model(vehicle: str, directory: Path, *, seed: int, k: int = 3,
                             width: int = 48, n: int = 600):
    from surrogate.model import SurrogateModel
    from surrogate.model_io import load_model, save_model
    from surrogate.network import NetConfig
    from surrogate.scaling import fit_scaling
    from surrogate.targets import TargetSettings

    rng = np.random.default_rng(seed)
    dist = InputDistribution.for_vehicle(vehicle)
    x = dist.sample(n, seed=rng)
    peak = field(vehicle, x)
    y = np.hstack([peak, 0.9 * peak])
    sc = fit_scaling(x, y)
    xs, ys = sc.scale_x(x), sc.scale_y(y)
    members = []
    for _ in range(k):
        w1 = rng.normal(0, 0.5, (7, width))
        b1 = rng.normal(0, 0.5, width)
        h = np.hstack([np.tanh(xs @ w1 + b1), np.ones((n, 1))])
        coef = np.linalg.solve(h.T @ h + 1e-6 * np.eye(width + 1), h.T @ ys)
        members.append([(w1.astype(np.float32), b1.astype(np.float32)),
                        (coef[:-1].astype(np.float32), coef[-1].astype(np.float32))])
    from highfidelity.inputs import InputLaw
    from highfidelity.vehicle.presets import resolve_vehicle, vehicle_identity

    veh = resolve_vehicle(vehicle)
    meta = {**vehicle_identity(veh), "input_law": InputLaw.for_vehicle(veh).to_dict(),
            "input_names": list(INPUT_NAMES), "sections_m": SECTIONS.tolist(),
            "training_range": {"lo": x.min(axis=0).tolist(), "hi": x.max(axis=0).tolist()},
            "targets": TargetSettings().to_dict(), "created_utc": "test",
            "metrics": {"r2_mean": 0.99, "rmse_mpa": 0.5}}
    save_model(SurrogateModel(members, NetConfig(7, 2 * SECTIONS.size, width, 1, "tanh"), sc, meta),
               directory)
    return load_model(directory, vehicle=vehicle)


def field_dataset(vehicle: str, cases, directory: Path):
    x = cases[list(INPUT_NAMES)].to_numpy()
    peak = field(vehicle, x)
    rows = [{"case_id": int(c), **dict(zip(INPUT_NAMES, map(float, xi))), "peak_stress_mpa": p.tolist(),
             "min_stress_mpa": [0.0] * SECTIONS.size,
             "cycles_ranges_mpa": [[float(v)] for v in p], "cycles_means_mpa": [[float(v) / 2] for v in p],
             "cycles_counts": [[0.5]] * SECTIONS.size, "max_wheel_flight_ms": 0.0, "peak_wheel_load_factor": 1.0, "peak_wheel_load_20hz_factor": 1.0, "transfer_start_x_m": 0.9, "wall_s": 0.0}
            for c, xi, p in zip(cases["case_id"], x, peak)]
    from highfidelity.inputs import InputLaw
    from highfidelity.vehicle.presets import resolve_vehicle, vehicle_digest

    v = resolve_vehicle(vehicle)
    write_dataset(directory, rows, [], {"vehicle": v.to_dict(), "vehicle_sha256": vehicle_digest(v),
                                        "input_law": InputLaw.for_vehicle(v).to_dict(),
                                        "solver_version": "analytic field",
                                        "sections_m": SECTIONS.tolist()})
    return load_dataset(directory)


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.nums, self.imgs, self.cells = [], [], []
        self._span = None
        self._td = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "span" and a.get("class") == "num":
            self._span = [a, ""]
        elif tag == "img":
            self.imgs.append(a)
        elif tag == "td":
            self._td = ["", 0]
        if self._td is not None and tag == "span" and a.get("class") == "num":
            self._td[1] += 1

    def handle_endtag(self, tag):
        if tag == "span" and self._span is not None:
            self.nums.append(tuple(self._span))
            self._span = None
        elif tag == "td" and self._td is not None:
            self.cells.append(tuple(self._td))
            self._td = None

    def handle_data(self, data):
        if self._span is not None:
            self._span[1] += data
        if self._td is not None:
            self._td[0] += data


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    models = {v: fit_random_feature_model(v, root / "models" / v, seed=i)
              for i, v in enumerate(("passenger", "freight"))}
    results = {}
    for v, m in models.items():
        cases = spot_check_cases(v, 4, seed=2)
        ds = field_dataset(v, cases, root / f"field-{v}")
        results[v] = compare(m, ds, labels=cases.attrs["labels"])
        results[v]["model"] = {"weights_sha256": m.metadata["weights_sha256"]}
    validation = summarize(results, seed=2, spot_checks_per_vehicle=4)
    rep = build_report(root / "out", model_dir=root / "models", validation=validation, seed=7,
                       simulate_root=None, solver_settings=SHORT, **FAST)
    return root, rep


def test_report_renders_with_every_figure_embedded(report):
    root, rep = report
    out = root / "out"
    doc = json.loads((out / "report.json").read_text())
    page = _Page()
    page.feed((out / "report.html").read_text())
    names = {"stress_time", "peak_along_rail", "stress_boxplot", "life_along_rail", "life_histograms",
             "sobol", "validation_parity", "validation_errors", "wheel_path", "contact_points"}
    expected = {f"{v}-{n}" for v in ("passenger", "freight") for n in names} | {
        "mix-life_along_rail", "mix-life_histograms"}
    assert set(doc["figures"]) == expected
    embedded = {a["data-figure"]: a["src"] for a in page.imgs}
    assert set(embedded) == expected
    for key, src in embedded.items():
        prefix = "data:image/png;base64,"
        assert src.startswith(prefix)
        png = base64.b64decode(src[len(prefix):])
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        assert png == (out / doc["figures"][key]).read_bytes()  # the file is the figure shown
    assert rep["html"] == str(out / "report.html")
    assert doc["validation"]["passed"] is True and doc["validation"]["spot_checks"] == 8


def _tolerance(text: str) -> float:
    """Half a unit in the last shown digit."""
    m = re.fullmatch(r"[+-]?[\d,]*\.?(\d*)(?:e([+-]\d+))?", text)
    assert m, text
    decimals = len(m.group(1))
    exp = int(m.group(2) or 0)
    return 0.5 * 10.0 ** (exp - decimals) * (1 + 1e-9)


def test_every_number_on_the_page_is_its_json(report):
    root, _ = report
    out = root / "out"
    doc = json.loads((out / "report.json").read_text())
    page = _Page()
    page.feed((out / "report.html").read_text())
    assert len(page.nums) > 300
    for attrs, text in page.nums:
        value = resolve_pointer(doc, attrs["data-key"])
        if attrs.get("data-null"):
            assert value is None and text == "∞"
            continue
        scale = float(attrs.get("data-scale", 1))
        shown = float(text.replace(",", ""))
        assert abs(shown - scale * value) <= _tolerance(text), (attrs["data-key"], text, value)
    # no table cell shows a number that is not such a JSON-backed number
    for text, n_spans in page.cells:
        t = text.strip().replace("≤", "").replace("≥", "").strip()
        if re.fullmatch(r"[+-]?[\d,]*\.?\d+(e[+-]\d+)?( – [+-]?[\d,]*\.?\d+(e[+-]\d+)?)?", t):
            assert n_spans >= 1, text


def test_life_numbers_are_those_of_frog_life(report):
    """The report's life answers equal an independent `frog life` query with the same
    seed and samples; the Sobol' indices find what the analytic field puts in: only speed
    and car-body mass act at the critical section (mass twice as strongly, so ≈ 4× the
    variance)."""
    root, _ = report
    doc = json.loads((root / "out" / "report.json").read_text())
    for v in ("freight", "mix"):
        res, _ = life_query(v, model_dir=root / "models", samples=FAST["samples"], seed=7,
                            interval_samples=FAST["interval_samples"])
        got = doc["mix" if v == "mix" else "vehicles"]
        got = got["life"] if v == "mix" else got[v]["life"]
        for lv, d in res["levels"].items():
            assert got[lv]["critical_section_m"] == d["critical_section_m"]
            for q, val in d["life_years_quantiles"].items():
                assert math.isclose(got[lv]["life_years_quantiles"][q], val, rel_tol=1e-12)
    for v in ("passenger", "freight"):
        sob = doc["vehicles"][v]["sobol"]
        assert sob["section_m"] == pytest.approx(X_CRIT[v], abs=0.16)
        ind = sob["indices"]
        top = sorted(INPUT_NAMES, key=lambda n: -ind[n]["total"])[:2]
        assert set(top) == {"speed_kmh", "car_body_mass_kg"}
        assert ind["car_body_mass_kg"]["total"] > 2 * ind["speed_kmh"]["total"]
        assert sum(ind[n]["total"] for n in INPUT_NAMES if n not in top) < 0.1


def test_p_fail_by_method_table(report):
    """The table P(life < T) by method: for every level the Monte Carlo entry is the
    report's own Monte Carlo count (its Clopper–Pearson interval around k/n), each
    method's estimate lies inside its own interval, and `auto` names subset simulation
    exactly where Monte Carlo saw fewer than 100 failing samples."""
    root, _ = report
    doc = json.loads((root / "out" / "report.json").read_text())
    t = doc["mix"]["p_fail_by_method"]
    assert t["target_years"] == REPORT_TARGET_YEARS and t["mc_samples"] == FAST["samples"]
    page = (root / "out" / "report.html").read_text()
    assert "by method</h3>" in page
    for lv, row in t["levels"].items():
        mc = row["mc"]
        if row["mc_failures"]:
            assert mc["p"] == pytest.approx(row["mc_failures"] / t["mc_samples"], rel=1e-12)
        else:  # Clopper–Pearson's bound for no failure in n samples
            assert mc["p"] is None
            assert mc["upper_bound"] == pytest.approx(1 - 0.05 ** (1 / t["mc_samples"]), rel=1e-12)
        assert mc["surrogate_evaluations"] == t["mc_samples"]
        for m in ("mc", "is", "subset"):
            if row[m]["p"] is None:  # no failing sample: an upper bound, no interval
                assert row[m]["ci"] is None and 0 < row[m]["upper_bound"] <= 1, (lv, m, row[m])
                continue
            lo, hi = row[m]["ci"]
            assert lo <= row[m]["p"] <= hi, (lv, m, row[m])
            assert row[m]["upper_bound"] is None
        assert row["auto"] == ("mc" if row["mc_failures"] >= 100 else "subset")
def test_life_table_next_to_report_json_holds_its_numbers(report):
    import pandas as pd

    from reliability.tables import LIFE_COLUMNS

    root, rep = report
    out = root / "out"
    doc = json.loads((out / "report.json").read_text())
    assert doc["tables"] == {"life": "life.csv", "stress": "stress.csv"}
    assert doc["format"] == "frog-fatigue/report/3"
    for blk in [doc["vehicles"]["passenger"], doc["vehicles"]["freight"], doc["mix"]]:
        counts = blk["life_histogram_counts"]  # once: the same at every level
        assert sum(counts) > 0
        for lv in blk["life"].values():
            assert len(lv["histogram_lg_life_years_edges"]) == len(counts) + 1
    from surrogate.prediction import STRESS_COLUMNS

    stress = pd.read_csv(out / "stress.csv")
    assert list(stress.columns) == list(STRESS_COLUMNS)
    for v in ("passenger", "freight"):
        rows = stress[stress.vehicle == v]
        np.testing.assert_allclose(rows.section_m, doc["vehicles"][v]["stress_distribution"]["sections_m"])
        assert (rows.peak_stress_members_min_mpa <= rows.peak_stress_mpa + 1e-3).all()
        assert (rows.peak_stress_mpa <= rows.peak_stress_members_max_mpa + 1e-3).all()
        # the fixture's models are uncalibrated: no calibrated interval in the table
        assert rows.peak_stress_low_mpa.isna().all() and rows.peak_stress_high_mpa.isna().all()
    table = pd.read_csv(out / "life.csv")
    # the report asks P(life < REPORT_TARGET_YEARS) of the mix, so the target columns are there
    assert list(table.columns) == list(LIFE_COLUMNS)
    mix_rows = table[table.vehicle == "mix"]
    assert (mix_rows.target_years == REPORT_TARGET_YEARS).all()
    # every row has its probability or, where no sample failed, its upper bound (one of the two)
    assert (mix_rows.p_fail_target.notna() != mix_rows.p_fail_target_upper_bound.notna()).all()
    n_sec = len(doc["vehicles"]["freight"]["stress_distribution"]["sections_m"])
    assert len(table) == 3 * 3 * n_sec  # passenger, freight, mix × 3 levels × sections
    for who, blocks in [(v, doc["vehicles"][v]["life"]) for v in ("passenger", "freight")] + [
            ("mix", doc["mix"]["life"])]:
        for lv, blk in blocks.items():
            rows = table[(table.vehicle == who) & (table.survival_pct == float(lv))]
            crit = rows[rows.is_critical_section]
            assert len(rows) == n_sec and len(crit) == 1
            assert crit.section_m.item() == pytest.approx(blk["critical_section_m"])
            for q, val in blk["life_years_quantiles"].items():
                assert crit[f"life_years_{q}"].item() == pytest.approx(val, rel=1e-9)
            lo, hi = blk["surrogate_interval_life_years"]["p50"]
            assert crit["life_years_p50_low"].item() == pytest.approx(lo, rel=1e-9)
            assert crit["life_years_p50_high"].item() == pytest.approx(hi, rel=1e-9)
            along = blk["along_rail_years"]["p50"]
            np.testing.assert_allclose(rows.life_years_p50.to_numpy(),
                                       [np.inf if v is None else v for v in along], rtol=1e-9)



# ------------------------------------------------------------------------ issue 23 --
def test_page_names_distribution_and_solver_versions_and_profiles(report):
    """The header names the distribution's version and, apart, the solver's (it said
    "frog-fatigue 0.3.0", the solver's); the wheel profiles read LMA / LM."""
    from highfidelity import __version__, distribution_version

    root, _ = report
    doc = json.loads((root / "out" / "report.json").read_text())
    page = (root / "out" / "report.html").read_text()
    assert doc["distribution_version"] == distribution_version()
    assert doc["solver_version"] == __version__
    assert f"frog-fatigue {distribution_version()} · solver {__version__} · generated" in page
    assert "The frog as the LMA wheel sees it" in page and "The frog as the LM wheel sees it" in page
    assert "lma wheel" not in page and "lm wheel" not in page


def test_a_probability_never_observed_shows_as_a_bound(report):
    """Every method's entry of the P(life < T) table with no failing sample shows
    ``< bound`` (its JSON pointer the upper bound), never a 0 or an ∞."""
    root, _ = report
    doc = json.loads((root / "out" / "report.json").read_text())
    page = (root / "out" / "report.html").read_text()
    never = [(lv, m) for lv, row in doc["mix"]["p_fail_by_method"]["levels"].items()
             for m in ("mc", "is", "subset") if row[m]["p"] is None]
    assert never  # 2,000 samples see no failure at 99 % (and the rare-event runs none either)
    for lv, m in never:
        key = f"/mix/p_fail_by_method/levels/{lv}/{m}"
        assert re.search(rf'&lt; <span class="num" data-key="{re.escape(key)}/upper_bound">', page), key
        assert f'data-key="{key}/p"' not in page


def test_the_spot_check_table_names_both_critical_sections_and_the_error_there(report):
    root, _ = report
    doc = json.loads((root / "out" / "report.json").read_text())
    page = (root / "out" / "report.html").read_text()
    assert re.search(r'spot checks \(<span class="num" data-key="/validation/spot_checks_per_vehicle">4'
                     r'</span> per vehicle\)', page)
    for v, r in doc["validation"]["vehicles"].items():
        assert r["critical_location_failures"] == sum(c["critical_location_failed"] for c in r["cases"])
        for i, c in enumerate(r["cases"]):
            key = f"/validation/vehicles/{v}/cases/{i}/error_at_solver_critical_rel"
            assert f'data-key="{key}"' in page


def test_a_negative_zero_is_written_without_its_sign(tmp_path):
    """A Sobol' estimate of −0.00004 is 0.000 on the page, not −0.000."""
    from reliability.reporting.page import _Page as Page

    pg = Page({"a": -4e-5, "b": -0.0123}, tmp_path)
    assert ">0.000</span>" in str(pg.num("/a", ".3f"))
    assert ">-0.012</span>" in str(pg.num("/b", ".3f"))


# ------------------------------------------------------------- walkthrough s12 --
def _summary_rows(page: str) -> list[str]:
    """The summary table's rows (the page's first table), as HTML."""
    table = page.split("<h2>Summary</h2>", 1)[1].split("</table>", 1)[0]
    return table.split("<tr>")[1:]


def test_the_summary_table_says_where_each_number_is(report):
    """The nominal passage's peak stress is written with the x of that peak, and the
    life-critical section apart under its own name: a row read "critical section 2.70 m |
    nominal peak stress 59.2 MPa", where 59.2 MPa was the peak at 1.00 m."""
    root, _ = report
    doc = json.loads((root / "out" / "report.json").read_text())
    page = (root / "out" / "report.html").read_text()
    head, *rows = _summary_rows(page)
    assert "nominal passage (solver): peak stress at x" in head
    assert "life-critical section" in head and ">critical section [m]" not in head
    for v, row in zip(doc["vehicles"], rows):
        cells = row.split("<td")
        peak = next(c for c in cells if f'data-key="/vehicles/{v}/passage/max_peak_stress_mpa"' in c)
        # the same cell: "<peak> MPa at <x> m", x the nominal passage's own peak section
        assert re.search(rf'max_peak_stress_mpa">[\d.]+</span> MPa at <span class="num" '
                         rf'data-key="/vehicles/{v}/passage/critical_section_m">[\d.]+</span> m', peak)
        life_cell = next(c for c in cells if f'data-key="/vehicles/{v}/life/99/critical_section_m"' in c)
        assert "passage" not in life_cell  # the life-critical section has a cell of its own
    assert 'data-key="/mix/life/99/critical_section_m"' in rows[-1]
    assert "The two need not coincide" in page


def test_the_console_summary_names_both_places_and_the_traffic_mix(report):
    """``frog report``'s text: per vehicle its life-critical section and median life, the
    nominal peak with the x of that peak, and the traffic mix's line (it was missing),
    worded as ``frog life``."""
    from reliability.report import summary_lines
    from reliability.reporting.summary import fmt_life

    root, rep = report
    lines = summary_lines(rep)
    for v, d in rep["vehicles"].items():
        lv = d["life"]["99"]
        alone = next(i for i, t in enumerate(lines) if t.startswith(f"  {v} alone, "))
        assert (f"survival 99 %: life-critical section x = {lv['critical_section_m']:.2f} m, median life "
                f"{fmt_life(lv['life_years_quantiles']['p50'])} years") in lines[alone]
        ps = d["passage"]
        assert lines[alone + 1] == (f"    nominal passage (solver): peak {ps['max_peak_stress_mpa']:.1f} MPa "
                                    f"at x = {ps['critical_section_m']:.2f} m")
    mix = rep["mix"]["life"]["99"]
    [line] = [t for t in lines if t.startswith("  traffic mix (")]
    assert "passenger 640/day, freight 1500/day" in line
    assert (f"survival 99 %: life-critical section x = {mix['critical_section_m']:.2f} m, median life "
            f"{fmt_life(mix['life_years_quantiles']['p50'])} years") in line
    # the fixture's models are uncalibrated: the life query's note, as frog life prints it
    assert rep["mix"]["predictive_interval"]["available"] is False
    assert "(calibrated surrogate interval: unavailable: " in line


def test_the_console_summary_gives_the_calibrated_interval_as_frog_life():
    from reliability.report import summary_lines

    life = {"99": {"critical_section_m": 1.1, "life_years_quantiles": {"p50": 122.3467},
                   "predictive_interval_life_years": {"p50": [119.976, 124.139]}}}
    rep = {"vehicles": {
        v: {"passage": {"max_peak_stress_mpa": 59.171, "critical_section_m": 1.0},
            "life": {"99": {"critical_section_m": 2.7, "life_years_quantiles": {"p50": None},
                            "predictive_interval_life_years": None}},
            "life_query": {"predictive_interval": {"available": False, "level": None,
                                                   "note": "unavailable: interval_samples = 0"}}}
        for v in ("passenger", "freight")},
        "mix": {"traffic": {"passenger": {"vehicles_per_day": 640.0},
                            "freight": {"vehicles_per_day": 1500.0}},
                "life": life, "predictive_interval": {"available": True, "level": 0.9}}}
    lines = summary_lines(rep)
    assert lines[-1] == ("  traffic mix (passenger 640/day, freight 1500/day), survival 99 %: "
                         "life-critical section x = 1.10 m, median life 122 years (calibrated 90 % "
                         "surrogate interval of the median: 120 .. 124 years)")
    assert lines[2] == ("  freight alone, survival 99 %: life-critical section x = 2.70 m, median life "
                        "inf years (calibrated surrogate interval: unavailable: interval_samples = 0)")
    assert lines[3] == "    nominal passage (solver): peak 59.2 MPa at x = 1.00 m"
