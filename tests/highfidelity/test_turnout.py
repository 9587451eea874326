"""Turnout parameters: Table 1 values (DESIGN §3.2), TOML round trip, and one-line errors
for bad input."""
import math

import pytest

from highfidelity.params import ParameterError
from highfidelity.track.assembly import build_track
from highfidelity.geometry.turnout import Turnout


def test_default_is_table_1():
    """Table 1 of the source study, converted to SI (kN/mm = 1e6 N/m)."""
    t = Turnout.default()
    assert t.youngs_modulus_pa == 214e9
    assert t.density_kg_m3 == 7850
    assert t.poisson_ratio == 0.3
    assert t.rail_pad_vertical_stiffness_n_per_m == 300e6
    assert t.plate_pad_vertical_stiffness_n_per_m == 60e6
    assert t.fastener_lateral_stiffness_n_per_m == 15e6
    assert t.head_contact_lateral_stiffness_n_per_m == 25e6
    assert t.jacking_block_lateral_stiffness_n_per_m == 50e6
    assert t.bolt_vertical_stiffness_n_per_m == t.bolt_lateral_stiffness_n_per_m == 10e9
    assert t.rail_pad_vertical_damping_n_s_per_m == 75e3  # Zhai et al. (2009)
    assert t.sleeper_spacing_m == 0.6 and t.elements_per_span == 4
    assert t.shear_modulus_pa == pytest.approx(214e9 / 2.6)
    # lateral layout: 1.505 m between rail centres (1435 mm gauge + one head width)
    assert t.y_point_m - t.y_plain_m == pytest.approx(1.505)


def test_extent_holds_a_whole_vehicle():
    """A CRH2 (20 m between first and last axle) stands wholly on undamped model track
    with its first axle at −3 m, and with its last axle at +3 m."""
    t = Turnout.default()
    span = 20.0
    assert -3.0 - span > t.x_start_m + t.end_damping_length_m
    assert 3.0 + span < t.x_end_m - t.end_damping_length_m


def test_toml_round_trip(tmp_path):
    t = Turnout.default().replace(elements_per_span=2, jacking_block_x_m=(1.2, 2.4))
    path = t.to_toml(tmp_path / "t.toml")
    assert Turnout.from_toml(path) == t
    t2 = t.replace(point_geometry_path=str(tmp_path / "geom.toml"))
    assert Turnout.from_toml(t2.to_toml(tmp_path / "t2.toml")) == t2


@pytest.mark.parametrize(
    "changes, match",
    [
        (dict(rail_pad_vertical_stiffness_n_per_m=-3e8), "rail_pad_vertical_stiffness_n_per_m"),
        (dict(plate_pad_vertical_stiffness_n_per_m=0.0), "out of range"),
        (dict(elements_per_span=0), "elements_per_span"),
        (dict(elements_per_span=2.5), "integer"),
        (dict(fastener_lateral_damping_n_s_per_m=math.nan), "finite"),
        (dict(rail_pad_stiffness=1.0), "did you mean 'rail_pad_vertical_stiffness_n_per_m'"),
        (dict(x_start_m=1.0), "x_start_m"),
        (dict(sleeper_offset_m=0.1), "multiple of the element"),
        (dict(jacking_block_x_m=(1.8, 9.0)), "wing_end_m"),
        (dict(jacking_block_x_m=("a",)), "jacking_block_x_m"),
        (dict(y_wing_m=0.7), "y_wing_far_m < y_point_m < y_wing_m"),
        (dict(head_contact_start_m=2.0), "head_contact_start_m"),
        (dict(end_damping_length_m=40.0), "end_damping_length_m"),
    ],
)
def test_bad_input_one_line_error(changes, match):
    """Negative stiffness, zero elements, unknown key, NaN and inconsistent layouts →
    ParameterError with a one-line message naming the field."""
    with pytest.raises(ParameterError, match=match) as exc:
        Turnout.default().replace(**changes)
    assert "\n" not in str(exc.value)


def test_coarser_and_finer_meshes_build():
    """Any elements_per_span ≥ 1 builds a consistent model (node count scales)."""
    for n in (1, 2):
        tr = build_track(Turnout.default().replace(elements_per_span=n))
        assert tr.rail("plain").n_elements == 108 * n
