"""Wall time of three model-building steps against their budgets: prints JSON.

Moved here from the tests (tests/highfidelity/test_contact.py, test_track.py,
test_point_rail.py), where wall-clock assertions failed on a loaded machine: the tests
keep the correctness checks, this script the timings.

* ``hertz_constants`` for 1000 contact stations in one vectorised call (budget 0.1 s);
* ``build_track`` of the default turnout: FE assembly (budget 2 s);
* ``PointRailGeometry.sections_along`` for 1000 stations on a fresh geometry, the
  section cache build included (budget 1 s).

Each is timed ``--repeat`` times after one warm-up call; the best and the median are
reported with the budget and whether the best meets it.
Run: ``python benchmarks/components.py [--repeat 5]``.
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np


def _time(fn, repeat: int) -> list[float]:
    fn()  # warm-up (imports, scipy, numba caches)
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)

    from highfidelity.contact.hertz import hertz_constants
    from highfidelity.geometry.point_rail import PointRailGeometry
    from highfidelity.track.assembly import build_track
    from highfidelity.geometry.turnout import Turnout

    crown = np.linspace(0.01, 0.5, 1000)
    x = np.linspace(0.0, 2.0, 1000)
    cases = {
        "hertz_constants_1000_stations": (
            lambda: hertz_constants(np.full(1000, 0.43), math.inf, crown), 0.1),
        "build_track_default_turnout": (lambda: build_track(Turnout.default()), 2.0),
        "sections_along_1000_stations_fresh_cache": (
            lambda: PointRailGeometry.from_file().sections_along(x), 1.0),
    }
    result = {"repeat": args.repeat}
    for name, (fn, budget) in cases.items():
        t = _time(fn, args.repeat)
        result[name] = {"best_s": min(t), "median_s": statistics.median(t), "budget_s": budget,
                        "within_budget": min(t) <= budget}
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
