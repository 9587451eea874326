"""The contact tables as the integrator reads them: :class:`ContactArrays`, the tuple both table
builders (:mod:`.tables`, :mod:`.cone`) return and :mod:`highfidelity.solver.integrator`'s
kernels take, and the contact-model codes it carries.

May import: numpy only.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["CONTACT_CONE", "CONTACT_PROFILE", "CONTACT_RAILS", "ContactArrays",
           "rail_node_arrays", "wheel_rail_candidates"]

#: Rails a wheel can touch, in contact-rail index order.
CONTACT_RAILS = ("plain", "wing", "point")


#: Contact models of :class:`ContactArrays` (``model``).
CONTACT_CONE = 0
CONTACT_PROFILE = 1


class ContactArrays(NamedTuple):
    """Contact candidates (wheel × rail it can touch) and the rails' tabulated geometry.

    Rails used by contact are numbered 0..nr-1; node arrays are concatenated with
    offsets.  Two contact models share the layout (``model``):

    * ``CONTACT_CONE`` (:mod:`highfidelity.contact.cone`): a conical tread on crowned
      rail tops; per rail a 1-D table on a uniform x grid (``g_x0``, ``g_dx``, ``g_nx``
      stations) of the contact line ``g_yline`` and the top lowering ``g_lower``;
      ``g_ny`` = 1.
    * ``CONTACT_PROFILE`` (:mod:`highfidelity.contact.tables`): real wheel and rail
      profiles; per rail a 2-D table over x and the wheelset's lateral displacement
      relative to the rail (``g_y0``, ``g_dy``, ``g_ny`` values), row-major from ``g_off``:
      unloaded gap ``g_gap``, contact offset ``g_yc``, slope ``g_tan``, rolling radius
      ``g_rad``.
    The Hertz and Kalker constants (``g_ch`` … ``g_c23``) follow the model's layout.
    Arrays a model does not use hold one dummy value.
    """
    model: int
    cand_ws: np.ndarray  # (nc,) wheelset 0..3
    cand_side: np.ndarray  # (nc,) +1 right (frog side), -1 left
    cand_rail: np.ndarray  # (nc,) contact-rail index
    node_off: np.ndarray  # (nr,)
    node_n: np.ndarray  # (nr,)
    node_x: np.ndarray  # (sum nodes,)
    vdofs: np.ndarray  # (sum nodes, 2) w, theta
    ldofs: np.ndarray  # (sum nodes, 2) v, psi
    g_off: np.ndarray  # (nr,)
    g_nx: np.ndarray  # (nr,)
    g_x0: np.ndarray  # (nr,)
    g_dx: float
    g_ny: int
    g_y0: float
    g_dy: float
    g_yline: np.ndarray  # cone: lateral position of the contact line, m
    g_lower: np.ndarray  # cone: rail top below the reference level (z down), m
    g_gap: np.ndarray  # profile: unloaded vertical gap, m
    g_yc: np.ndarray  # profile: contact's lateral offset from the wheelset centre, m
    g_tan: np.ndarray  # profile: rail-surface slope dz_up/dy at the contact (track frame)
    g_rad: np.ndarray  # profile: wheel rolling radius at the contact, m
    g_ch: np.ndarray  # Hertz constant N = c δ_n^1.5
    g_a1: np.ndarray  # longitudinal semi-axis per N^(1/3)
    g_b1: np.ndarray  # lateral semi-axis per N^(1/3)
    g_c11: np.ndarray
    g_c22: np.ndarray
    g_c23: np.ndarray
    x_min: np.ndarray  # (nr,) contact possible for x in [x_min, x_max]
    x_max: np.ndarray


def rail_node_arrays(track) -> dict:
    """The contact rails' nodes as :class:`ContactArrays` holds them (``node_off``,
    ``node_n``, ``node_x``, ``vdofs``, ``ldofs``): ``track`` is a
    :class:`highfidelity.track.model.TrackModel`."""
    node_off, node_n, node_x, vdofs, ldofs = [], [], [], [], []
    off = 0
    for name in CONTACT_RAILS:
        rail = track.rail(name)
        node_off.append(off)
        node_n.append(rail.node_x_m.size)
        off += rail.node_x_m.size
        node_x.append(rail.node_x_m)
        vdofs.append(np.stack([rail.dof_w, rail.dof_theta], axis=1))
        ldofs.append(np.stack([rail.dof_v, rail.dof_psi], axis=1))
    return dict(node_off=np.array(node_off, dtype=np.int64),
                node_n=np.array(node_n, dtype=np.int64),
                node_x=np.ascontiguousarray(np.concatenate(node_x), dtype=float),
                vdofs=np.ascontiguousarray(np.concatenate(vdofs), dtype=np.int64),
                ldofs=np.ascontiguousarray(np.concatenate(ldofs), dtype=np.int64))


def wheel_rail_candidates() -> tuple[dict, tuple[str, ...]]:
    """Every wheel on every rail of its side (left: plain; right, the frog side: wing and
    point) as :class:`ContactArrays` holds them (``cand_ws``, ``cand_side``,
    ``cand_rail``), and their labels ``axle<k>-<left|right>-<rail>``."""
    cand_ws, cand_side, cand_rail, labels = [], [], [], []
    for ws in range(4):
        for side, rails in ((-1.0, ("plain",)), (1.0, ("wing", "point"))):
            for rname in rails:
                cand_ws.append(ws)
                cand_side.append(side)
                cand_rail.append(CONTACT_RAILS.index(rname))
                labels.append(f"axle{ws + 1}-{'right' if side > 0 else 'left'}-{rname}")
    return (dict(cand_ws=np.array(cand_ws, dtype=np.int64), cand_side=np.array(cand_side),
                 cand_rail=np.array(cand_rail, dtype=np.int64)), tuple(labels))
