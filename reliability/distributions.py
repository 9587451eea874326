"""The joint distribution of the 7 random inputs (DESIGN §4): the sampling side of an
:class:`highfidelity.inputs.InputLaw` (which holds the parameters, one source for the
design, the model's record, the validation's tail cases and this engine).

Each input is an independent normal with its mean at the vehicle's nominal value and the
CoV of the law (default :data:`highfidelity.inputs.RANDOM_INPUTS`'), **truncated at
mean ± T·sd** (default ``T = TRUNCATION_SIGMA = 4``) — the truncation happens here, in the inverse CDF
(:meth:`InputDistribution.ppf`), so every sampler (MC, LHS, Sobol) and the standard-normal
map of the rare-event estimators see the same truncated law.  With CoV ≤ 0.2 the lower
bound is ≥ 0.2 × mean > 0: no negative or zero stiffness, mass, speed or friction can be
drawn (checked at construction), and the removed mass 2Φ(−4) ≈ 6.3e-5 per input is
spread over the support by renormalisation.  Independence between the inputs is an
assumption (no correlation data in the source).

References
----------
.. [1] Johnson, Kotz, Balakrishnan (1994). *Continuous Univariate Distributions*, vol. 1,
   2nd ed., §10.1 (truncated normal).
.. [2] Rosenblatt, M. (1952). Remarks on a multivariate transformation. *Ann. Math.
   Statist.* 23(3), 470–472 (iso-probabilistic map to standard normal space).
"""
from __future__ import annotations

from typing import Mapping

import math

import numpy as np
from numba import get_num_threads, njit, prange

from highfidelity.kernel_cache import guard
from highfidelity.inputs import INPUT_NAMES, RANDOM_INPUTS, TRUNCATION_SIGMA, InputLaw
from highfidelity.params import ParameterError, check_number, did_you_mean

from .sampling import SeedLike, UnitStream

guard(__file__, depends_on=("highfidelity",))  # numba's cache current (kernel_cache)

__all__ = ["InputDistribution", "ndtri_as241"]

#: Φ(−4), the mass cut off each tail at the default truncation, exactly as
#: ``scipy.special.ndtr(-4.0)`` gives it: the inverse CDF of ``frog life`` then needs no
#: scipy.special (an import of ≈ 0.1 s; tests/reliability/test_distributions.py checks
#: the value bit for bit).  Other truncations call scipy.
_P_CUT_AT_4 = 3.167124183311986e-05


def ndtr(x):
    """Standard normal CDF (scipy.special.ndtr, imported when first needed)."""
    from scipy.special import ndtr as f

    return f(x)


def ndtri(p):
    """Standard normal quantile (scipy.special.ndtri, imported when first needed)."""
    from scipy.special import ndtri as f

    return f(p)


# --- kernels ---------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _as241_central(q):
    """AS 241's central rational function, Φ⁻¹(½ + q) for |q| ≤ 0.425 (one place for
    :func:`ndtri_as241` and the vectorised :func:`_ppf_central`)."""
    r = 0.180625 - q * q
    num = (((((((2509.0809287301226727 * r + 33430.575583588128105) * r
                + 67265.770927008700853) * r + 45921.953931549871457) * r
              + 13731.693765509461125) * r + 1971.5909503065514427) * r
            + 133.14166789178437745) * r + 3.387132872796366608)
    den = (((((((5226.495278852545925 * r + 28729.085735721942674) * r
                + 39307.89580009271061) * r + 21213.794301586595867) * r
              + 5394.1960214247511077) * r + 687.1870074920579083) * r
            + 42.313330701600911252) * r + 1.0)
    return q * num / den


@njit(cache=True)
def ndtri_as241(p):
    """Standard normal quantile Φ⁻¹(p), Wichura's AS 241 (PPND16, ~1e-16 relative).

    References
    ----------
    .. [1] Wichura, M. J. (1988). Algorithm AS 241: The percentage points of the normal
       distribution. *Appl. Statist.* 37(3), 477–484.
    """
    q = p - 0.5
    if abs(q) <= 0.425:
        return _as241_central(q)
    r = p if q < 0.0 else 1.0 - p
    if r <= 0.0:
        return -np.inf if q < 0.0 else np.inf
    r = math.sqrt(-math.log(r))
    if r <= 5.0:
        r -= 1.6
        num = (((((((7.7454501427834140764e-4 * r + 0.0227238449892691845833) * r
                    + 0.24178072517745061177) * r + 1.27045825245236838258) * r
                  + 3.64784832476320460504) * r + 5.7694972214606914055) * r
                + 4.6303378461565452959) * r + 1.42343711074968357734)
        den = (((((((1.05075007164441684324e-9 * r + 5.475938084995344946e-4) * r
                    + 0.0151986665636164571966) * r + 0.14810397642748007459) * r
                  + 0.68976733498510000455) * r + 1.6763848301838038494) * r
                + 2.05319162663775882187) * r + 1.0)
    else:
        r -= 5.0
        num = (((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r
                    + 0.0012426609473880784386) * r + 0.026532189526576123093) * r
                  + 0.29656057182850489123) * r + 1.7848265399172913358) * r
                + 5.4637849111641143699) * r + 6.6579046435011037772)
        den = (((((((2.04426310338993978564e-15 * r + 1.4215117583164458887e-7) * r
                    + 1.8463183175100546818e-5) * r + 7.868691311456132591e-4) * r
                  + 0.0148753612908506148525) * r + 0.13692988092273580531) * r
                + 0.59983220655588793769) * r + 1.0)
    v = num / den
    return -v if q < 0.0 else v


@njit(cache=True, error_model="numpy")
def _ppf_central(uf, k0, k1, p_cut, p_keep, z):
    """z = Φ⁻¹(p_cut + t p_keep), t = min(u, 1 − u), by AS 241's central rational
    function for every element k0..k1 of the flat ``uf`` (branch-free, so it vectorises;
    the tail elements, |p − ½| > 0.425, are overwritten by :func:`_ppf_tails`).  The
    same operations in the same order as :func:`ndtri_as241`'s central branch."""
    for k in range(k0, k1):
        uu = uf[k]
        t = uu if uu <= 0.5 else 1.0 - uu
        z[k] = _as241_central((p_cut + t * p_keep) - 0.5)


@njit(cache=True)
def _ppf_tails(uf, k0, k1, p_cut, p_keep, z):
    """The tail elements of k0..k1 (|p − ½| > 0.425, about 15 % of them) by
    :func:`ndtri_as241`, gathered first without a branch, block by block."""
    blk = 4096
    idx = np.empty(blk, dtype=np.int64)
    for b0 in range(k0, k1, blk):
        nt = 0
        for k in range(b0, min(k1, b0 + blk)):
            uu = uf[k]
            t = uu if uu <= 0.5 else 1.0 - uu
            p = p_cut + t * p_keep
            idx[nt] = k
            nt += abs(p - 0.5) > 0.425
        for a in range(nt):
            k = idx[a]
            uu = uf[k]
            t = uu if uu <= 0.5 else 1.0 - uu
            z[k] = ndtri_as241(p_cut + t * p_keep)


@njit(parallel=True, cache=True)
def _trunc_ppf(u, means, sds, p_cut, p_keep, out, n_threads):
    """x = μ + σ Φ⁻¹(Φ(−T) + u (1 − 2Φ(−T))) for every element (the nearer tail:
    −Φ⁻¹(Φ(−T) + (1 − u)(1 − 2Φ(−T))) above u = ½), rows split over threads; each
    part in three passes (the central rational function for all, the tails, the sign
    and the affine map) — the same arithmetic per element as one ``ndtri_as241`` call."""
    n, d = u.shape
    k = max(1, n_threads)
    uf = u.reshape(n * d)
    zf = out.reshape(n * d)
    for t in prange(k):
        i0 = t * n // k
        i1 = (t + 1) * n // k
        _ppf_central(uf, i0 * d, i1 * d, p_cut, p_keep, zf)
        _ppf_tails(uf, i0 * d, i1 * d, p_cut, p_keep, zf)
        for i in range(i0, i1):
            for j in range(d):
                zz = out[i, j]
                out[i, j] = means[j] + sds[j] * (zz if u[i, j] <= 0.5 else -zz)


class InputDistribution:
    """Independent truncated normals over the 7 inputs, in ``INPUT_NAMES`` order.

    Parameters
    ----------
    means : Mapping[str, float]
        Mean (= nominal value) of every input, in the unit its name carries.
    covs : Mapping[str, float], optional
        Coefficients of variation overriding those of ``RANDOM_INPUTS`` (0 fixes an input).
    truncation_sigma : float, optional
        Truncation at mean ± ``truncation_sigma`` · sd (default ``TRUNCATION_SIGMA``).
    """

    def __init__(self, means: Mapping[str, float], covs: Mapping[str, float] | None = None,
                 *, truncation_sigma: float = TRUNCATION_SIGMA) -> None:
        self.names: tuple[str, ...] = INPUT_NAMES
        for key in list(means) + list(covs or {}):
            if key not in INPUT_NAMES:
                raise ParameterError(
                    f"distribution: unknown input {key!r}{did_you_mean(key, INPUT_NAMES)}"
                )
        missing = [n for n in INPUT_NAMES if n not in means]
        if missing:
            raise ParameterError(f"distribution: missing mean of {', '.join(missing)}")
        law = InputLaw(tuple(means[n] for n in INPUT_NAMES),
                       tuple((covs or {}).get(r.name, r.cov) for r in RANDOM_INPUTS),
                       truncation_sigma)
        self._set_law(law)

    def _set_law(self, law: InputLaw) -> None:
        self.law = law
        self.truncation_sigma = law.truncation_sigma
        self.means, self.sds = law.moments()
        self.covs = np.array(law.covs)
        self.lo = self.means - self.truncation_sigma * self.sds
        self.hi = self.means + self.truncation_sigma * self.sds
        # Φ(−T): lower-tail mass removed by the truncation; 1 − 2Φ(−T) the kept mass
        self._p_cut = (_P_CUT_AT_4 if self.truncation_sigma == 4.0
                       else float(ndtr(-self.truncation_sigma)))
        self._p_keep = 1.0 - 2.0 * self._p_cut

    # --- construction ------------------------------------------------------------------
    @classmethod
    def for_vehicle(cls, name, covs: Mapping[str, float] | None = None,
                    **kwargs) -> "InputDistribution":
        """Means at the nominal values of a vehicle (a preset, an alias, a vehicle file or a
        :class:`highfidelity.vehicle.model.Vehicle`)."""
        from highfidelity.vehicle.case import nominal_inputs  # lazy: keeps import light

        return cls(nominal_inputs(name), covs, **kwargs)

    @classmethod
    def from_law(cls, law: InputLaw) -> "InputDistribution":
        """The distribution of an :class:`highfidelity.inputs.InputLaw` (a design's, a
        model's record)."""
        if not isinstance(law, InputLaw):
            raise ParameterError(f"distribution: expected an InputLaw, got {type(law).__name__}")
        obj = cls.__new__(cls)
        obj.names = INPUT_NAMES
        obj._set_law(law)
        return obj

    @property
    def d(self) -> int:
        return len(self.names)

    @property
    def support(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): the truncation bounds, mean ∓ T·sd."""
        return self.lo.copy(), self.hi.copy()

    def to_dict(self) -> dict:
        return self.law.to_dict()

    # --- moments of the truncated law ----------------------------------------------------
    def mean(self) -> np.ndarray:
        """Mean of each truncated input (= the normal's mean: symmetric truncation)."""
        return self.means.copy()

    def std(self) -> np.ndarray:
        """Standard deviation of each truncated input: σ √(1 − 2Tφ(T)/(1 − 2Φ(−T)))."""
        t = self.truncation_sigma
        phi = np.exp(-0.5 * t * t) / np.sqrt(2 * np.pi)
        return self.sds * np.sqrt(1.0 - 2.0 * t * phi / self._p_keep)

    # --- maps ----------------------------------------------------------------------------
    def _z_from_lower_tail(self, q: np.ndarray) -> np.ndarray:
        """Standardised truncated-normal quantile for lower-tail probability q ≤ 1/2."""
        return ndtri(self._p_cut + q * self._p_keep)

    def _check_cols(self, a, what: str) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != self.d:
            raise ParameterError(f"distribution: expected {what} of shape (n, {self.d}), got {a.shape}")
        return a

    def ppf(self, u) -> np.ndarray:
        """Inverse CDF: unit-cube points ``u`` (n, 7) → inputs ``x`` (n, 7).

        ``x = μ + σ Φ⁻¹(Φ(−T) + u (1 − 2Φ(−T)))``, evaluated on the nearer tail for accuracy;
        u = 0 and u = 1 map to the truncation bounds.
        """
        u = self._check_cols(u, "u")
        if np.any((u < 0) | (u > 1)):
            raise ParameterError("distribution: u must lie in [0, 1]")
        out = np.empty(u.shape)
        _trunc_ppf(np.ascontiguousarray(u), self.means, self.sds, self._p_cut, self._p_keep, out,
                   get_num_threads())
        return out

    def cdf(self, x) -> np.ndarray:
        """CDF of each input at ``x`` (n, 7) (0 below, 1 above the support)."""
        x = self._check_cols(x, "x")
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(self.sds > 0, (x - self.means) / self.sds, 0.0)
        f = (ndtr(z) - self._p_cut) / self._p_keep
        return np.clip(f, 0.0, 1.0)

    def sample(self, n: int, *, method: str = "mc", seed: SeedLike = None) -> np.ndarray:
        """``n`` input vectors (n, 7) by ``"mc"``, ``"lhs"`` or ``"sobol"``, seeded."""
        return self.ppf(UnitStream(self.d, method=method, seed=seed).take(n))

    def from_standard_normal(self, u) -> np.ndarray:
        """Map standard-normal points ``u`` (n, 7) to inputs: ``x = F⁻¹(Φ(u))``."""
        u = self._check_cols(u, "u")
        q = ndtr(-np.abs(u))  # tail probability, accurate far out
        z = self._z_from_lower_tail(q)
        np.negative(z, out=z, where=u > 0)
        return self.means + self.sds * z

    def to_standard_normal(self, x) -> np.ndarray:
        """Map inputs ``x`` (n, 7) to standard normal space: ``u = Φ⁻¹(F(x))``.

        Points on the truncation bounds map to ∓inf; points outside raise.
        """
        x = self._check_cols(x, "x")
        tol = 1e-12 * np.maximum(np.abs(self.lo), np.abs(self.hi))
        if np.any((x < self.lo - tol) | (x > self.hi + tol)):
            raise ParameterError("distribution: x outside the truncated support")
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(self.sds > 0, (x - self.means) / self.sds, 0.0)
        q = (ndtr(-np.abs(z)) - self._p_cut) / self._p_keep  # tail probability of x
        u = ndtri(np.clip(q, 0.0, 0.5))
        np.negative(u, out=u, where=z > 0)
        return u

    def __repr__(self) -> str:
        body = ", ".join(f"{n}={m:g}±{c:g}" for n, m, c in zip(self.names, self.means, self.covs))
        return f"InputDistribution({body}; truncated at ±{self.truncation_sigma:g} sd)"
