"""Seeded sampling of the unit hypercube: Monte Carlo, Latin hypercube, scrambled Sobol.

One RNG policy for the whole reliability layer: a keyword-only
``seed: int | np.random.Generator | None`` normalised by :func:`as_generator`;
independent child streams come from :func:`spawn` (``numpy`` ``SeedSequence`` spawning), so
the same seed always gives the same answer and parallel or per-vehicle streams never
overlap.

:class:`UnitStream` hands out samples batch by batch for the streaming engine:

* ``"mc"`` — i.i.d. uniform; the sequence does not depend on the batch size.
* ``"sobol"`` — one scrambled Sobol' sequence (Owen scrambling with digital shift,
  ``scipy.stats.qmc.Sobol``) continued across batches; independent of the batch size.  The
  first draw is a power of two so its balance property holds.
* ``"lhs"`` — a Latin hypercube per batch (a design of ``n`` points needs ``n`` up front;
  stratifying each batch keeps memory bounded).  Results depend on the batch size.

References
----------
.. [1] McKay, Beckman, Conover (1979). A comparison of three methods for selecting values
   of input variables. *Technometrics* 21(2), 239–245.
.. [2] Owen, A. B. (1998). Scrambling Sobol' and Niederreiter–Xing points. *J. Complexity*
   14(4), 466–489.
"""
from __future__ import annotations

import numpy as np

from highfidelity.params import ParameterError, check_number, did_you_mean
from highfidelity.seeds import SeedLike, as_generator  # the seed policy, re-exported here

__all__ = ["METHODS", "as_generator", "spawn", "unit_samples", "UnitStream"]

METHODS = ("mc", "lhs", "sobol")


def spawn(seed: SeedLike, n: int) -> list[np.random.Generator]:
    """``n`` independent child generators of ``seed`` (deterministic for an int seed)."""
    n = int(check_number("spawn.n", n, 0, integer=True))
    return as_generator(seed).spawn(n)


def _check_method(method: str) -> str:
    if method not in METHODS:
        raise ParameterError(
            f"sampling: unknown method {method!r}{did_you_mean(method, METHODS)}; "
            f"allowed: {', '.join(METHODS)}"
        )
    return method


def _qmc():
    """scipy.stats.qmc, imported on first use: scipy.stats takes ≈ 1 s to import, more
    than a whole Monte Carlo life query (which never needs it)."""
    from scipy.stats import qmc

    return qmc


class UnitStream:
    """Samples of the unit hypercube [0, 1)^d, drawn batch by batch.

    Parameters
    ----------
    d : int
        Dimension.
    method : {"mc", "lhs", "sobol"}
    seed : int, Generator or None, keyword-only
    """

    def __init__(self, d: int, *, method: str = "mc", seed: SeedLike = None) -> None:
        self.d = int(check_number("sampling.d", d, 1, integer=True))
        self.method = _check_method(method)
        self._rng = as_generator(seed)
        self._sobol = (_qmc().Sobol(self.d, scramble=True, rng=self._rng)
                       if self.method == "sobol" else None)
        self._buffer = np.empty((0, self.d))
        self.n_drawn = 0

    def take(self, n: int) -> np.ndarray:
        """The next ``n`` points, shape ``(n, d)``, float64."""
        n = int(check_number("sampling.n", n, 0, integer=True))
        if self.method == "mc":
            out = self._rng.random((n, self.d))
        elif self.method == "lhs":
            out = (_qmc().LatinHypercube(self.d, rng=self._rng).random(n) if n
                   else np.empty((0, self.d)))
        else:
            out = self._take_sobol(n)
        self.n_drawn += n
        return out

    def _take_sobol(self, n: int) -> np.ndarray:
        have = self._buffer.shape[0]
        if have >= n:
            out, self._buffer = self._buffer[:n], self._buffer[n:]
            return out
        need = n - have
        if self._sobol.num_generated == 0:
            # first draw: a power of two keeps the balance properties (and scipy quiet)
            m = max(0, int(np.ceil(np.log2(need))))
            fresh = self._sobol.random_base2(m)
        else:
            fresh = self._sobol.random(need)
        allp = np.concatenate([self._buffer, fresh]) if have else fresh
        out, self._buffer = allp[:n], allp[n:]
        return out


def unit_samples(n: int, d: int, *, method: str = "mc", seed: SeedLike = None) -> np.ndarray:
    """``n`` points of [0, 1)^d in one go (a single LHS design for ``"lhs"``)."""
    return UnitStream(d, method=method, seed=seed).take(n)
