"""The toolkit's one seed policy: ``seed: int | numpy.random.Generator | None``, normalised
here (never the global ``np.random``; ``None`` draws fresh entropy; ``0`` is a seed).

Core layer: imports numpy and :mod:`highfidelity.params`.
"""
from __future__ import annotations

import numpy as np

from .params import ParameterError

__all__ = ["SeedLike", "as_generator"]

SeedLike = int | np.random.Generator | None


def as_generator(seed: SeedLike) -> np.random.Generator:
    """Normalise ``seed`` (int, Generator or None) to a Generator (``None``: fresh entropy);
    a bool, a float or a negative integer is refused with one line."""
    if isinstance(seed, (bool, float)):
        raise ParameterError(f"seed: expected an integer, a numpy Generator or None, got {seed!r}")
    if isinstance(seed, (int, np.integer)) and seed < 0:
        raise ParameterError(f"seed: expected a non-negative integer, got {seed!r}")
    try:
        return np.random.default_rng(seed)
    except (TypeError, ValueError):
        raise ParameterError(
            f"seed: expected a non-negative integer, a numpy Generator or None, got {seed!r}"
        ) from None
