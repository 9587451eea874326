"""One network distilled from the ensemble: the central value at a K-th of the cost.

The life engine pushes millions of samples through the surrogate; the ensemble mean costs
K forward passes per sample.  A single *student* network of the members' shape, trained
to reproduce the ensemble mean (knowledge distillation, Hinton et al. 2015; for
regression ensembles Buciluǎ et al. 2006), answers at 1/K of the FLOPs.  Its targets are
the ensemble's own outputs, so it can be trained on as many inputs as wanted without any
solver run:

* inputs: the training runs themselves plus ``n_samples`` seeded draws of independent
  normals with each input's mean and standard deviation over the training design,
  clipped to the training box — the region the members were fitted on (a uniform box
  would put most points in its corners, far outside the design, where the members only
  extrapolate);
* targets: the ensemble mean (scaled like the training targets);
* training: :func:`surrogate.train.fit_member` with the tuned architecture, larger
  batches and early stopping on a seeded validation split of these points.

The student replaces the ensemble mean only where speed matters (the life engine's
central answer, :meth:`surrogate.model.SurrogateModel.predict_fast`); ``frog predict``,
``frog validate`` and the intervals use the members.  Its error against held-out solver
runs is reported next to the ensemble's (``student`` in the training report).

References
----------
.. [1] Hinton, G., Vinyals, O., Dean, J. (2015). Distilling the knowledge in a neural
   network. arXiv:1503.02531.
.. [2] Buciluǎ, C., Caruana, R., Niculescu-Mizil, A. (2006). Model compression. KDD,
   535–541.
"""
from __future__ import annotations

import logging

import numpy as np

from highfidelity.params import check_number

from .train import MemberResult, TrainConfig, fit_member

__all__ = ["distill", "distill_inputs", "DEFAULT_DISTILL_SAMPLES", "student_config"]

log = logging.getLogger(__name__)

#: Synthetic inputs the student is fitted on (besides the training runs).
DEFAULT_DISTILL_SAMPLES = 16384


def distill_inputs(x_train, n_samples: int, *, seed) -> np.ndarray:
    """The training inputs plus ``n_samples`` seeded draws inside their box (module notes)."""
    x = np.asarray(x_train, dtype=np.float64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((int(n_samples), x.shape[1]))
    draws = np.clip(x.mean(axis=0) + x.std(axis=0) * z, lo, hi)
    return np.vstack([x, draws])


def student_config(tuned: TrainConfig) -> TrainConfig:
    """The tuned architecture, trained on many points: larger batches, fewer epochs."""
    return tuned.replace(batch_size=256, max_epochs=400, patience=40, val_fraction=0.1,
                         learning_rate=min(tuned.learning_rate, 3e-3), weight_decay=0.0)


def distill(forward, scaling, x_train, tuned: TrainConfig, *, seed: int,
            n_samples: int = DEFAULT_DISTILL_SAMPLES) -> MemberResult:
    """Fit the student to the ensemble ``forward`` (an :class:`~surrogate.network.EnsembleForward`).

    Parameters
    ----------
    forward : EnsembleForward
        The trained ensemble (target units).
    scaling : Scaling
        The ensemble's scalers (the student shares them).
    x_train : ndarray (n, 7)
        The runs the members were fitted on (defines the region).
    tuned : TrainConfig
        The members' configuration (architecture).
    seed : int
        Seeds the inputs, the split, the initial weights and the batch order.
    n_samples : int
        Synthetic inputs besides the training runs.

    Returns
    -------
    MemberResult
        The student's layers in scaled units (as a member's).
    """
    n_samples = int(check_number("train-surrogate.distill_samples", n_samples, 0, 10_000_000,
                                 integer=True))
    s_x, s_fit = (int(c.generate_state(1)[0]) for c in np.random.SeedSequence(int(seed)).spawn(2))
    x = distill_inputs(x_train, n_samples, seed=s_x)
    y = forward.mean(x).astype(np.float64)
    res = fit_member(scaling.scale_x(x), scaling.scale_y(y), student_config(tuned), seed=s_fit)
    log.info("student: %d points, val loss %.3g after %d epochs (%.1f s)", x.shape[0],
             res.best_val_loss, res.epochs, res.train_s)
    return res
