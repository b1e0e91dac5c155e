"""ISO 2768 table look-ups, the TOML file and the ISO 14253-1 decisions."""

from __future__ import annotations

import pytest

from curvhist.errors import MeshError
from curvhist.inspect.tolerances import (
    Tolerances,
    angular_tolerance,
    blend_radius_tolerance,
    decide,
    flatness_tolerance,
    linear_tolerance,
    perpendicularity_tolerance,
    read_tolerances,
    run_out_tolerance,
    symmetry_tolerance,
)


@pytest.mark.parametrize(
    ("size", "grade", "expected"),
    [
        (0.5, "m", 0.1),
        (3.0, "m", 0.1),  # the upper bound belongs to its range: "over 0.5 up to 3"
        (3.01, "m", 0.1),
        (6.0, "m", 0.1),
        (6.5, "m", 0.2),
        (30.0, "m", 0.2),
        (30.5, "m", 0.3),
        (120.0, "m", 0.3),
        (200.0, "m", 0.5),
        (500.0, "m", 0.8),
        (1500.0, "m", 1.2),
        (3000.0, "m", 2.0),
        (10.0, "f", 0.1),
        (100.0, "f", 0.15),
        (10.0, "c", 0.5),
        (10.0, "v", 1.0),
    ],
)
def test_iso_2768_1_linear(size, grade, expected):
    assert linear_tolerance(size, grade) == expected


def test_iso_2768_1_linear_has_no_v_tolerance_under_3_mm_and_none_above_4000():
    with pytest.raises(ValueError, match="no tolerance"):
        linear_tolerance(2.0, "v")
    with pytest.raises(ValueError, match="no tolerance above"):
        linear_tolerance(4500.0, "m")


@pytest.mark.parametrize(
    ("leg", "grade", "degrees"),
    [
        (5.0, "m", 1.0),
        (10.0, "m", 1.0),
        (20.0, "m", 0.5),
        (80.0, "m", 20 / 60),
        (200.0, "m", 10 / 60),
        (900.0, "m", 5 / 60),
        (5.0, "c", 1.5),
        (5.0, "v", 3.0),
    ],
)
def test_iso_2768_1_angular(leg, grade, degrees):
    assert angular_tolerance(leg, grade) == pytest.approx(degrees)


@pytest.mark.parametrize(
    ("length", "grade", "zone"),
    [
        (10.0, "K", 0.05),
        (20.0, "K", 0.1),
        (50.0, "K", 0.2),
        (200.0, "K", 0.4),
        (2000.0, "K", 0.8),
        (5.0, "H", 0.02),
        (5.0, "L", 0.1),
    ],
)
def test_iso_2768_2_flatness(length, grade, zone):
    assert flatness_tolerance(length, grade) == zone


def test_iso_2768_2_perpendicularity_symmetry_run_out():
    assert perpendicularity_tolerance(80.0, "K") == 0.4
    assert perpendicularity_tolerance(150.0, "K") == 0.6
    assert perpendicularity_tolerance(150.0, "H") == 0.3
    assert symmetry_tolerance(50.0, "K") == 0.6
    assert symmetry_tolerance(500.0, "K") == 0.8
    assert run_out_tolerance("K") == 0.2 and run_out_tolerance("H") == 0.1


@pytest.mark.parametrize(
    ("radius", "grade", "expected"),
    [(0.5, "m", 0.2), (3.0, "m", 0.2), (3.5, "f", 0.5), (6.0, "m", 0.5), (8.0, "m", 1.0)]
    + [(2.0, "c", 0.4), (5.0, "v", 1.0), (40.0, "c", 2.0)],
)
def test_iso_2768_1_table_2_blend_radii(radius, grade, expected):
    assert blend_radius_tolerance(radius, grade) == expected


def test_fillet_radii_take_table_2_and_sizes_table_1():
    tolerances = Tolerances()
    assert tolerances.tolerance("minor_radius:N1", "minor_radius", 2.0, 5.0)[0] == 0.2
    assert tolerances.tolerance("radius:N1", "radius", 10.0, 5.0)[0] == 1.0
    assert tolerances.tolerance("diameter:N1", "diameter", 10.0, 5.0)[0] == 0.2
    assert tolerances.tolerance("major_radius:N1", "major_radius", 10.0, 5.0)[0] == 0.2


def test_defaults_are_m_and_k():
    tolerances = Tolerances()
    assert tolerances.tolerance("diameter:R1", "diameter", 20.0, 30.0)[0] == 0.2
    assert tolerances.tolerance("flatness:R1", "flatness", 0.0, 50.0)[0] == 0.2
    assert tolerances.tolerance("angle:R1-R2", "angle", 90.0, 20.0)[0] == 0.5


def test_toml_overrides_by_feature_then_kind(tmp_path):
    path = tmp_path / "tol.toml"
    path.write_text(
        '[general]\nlinear = "f"\n[kinds]\nflatness = 0.03\n'
        '[features."flatness:R2"]\ntolerance = 0.01\n'
    )
    tolerances = read_tolerances(str(path))
    assert tolerances.tolerance("flatness:R2", "flatness", 0.0, 50.0)[0] == 0.01
    assert tolerances.tolerance("flatness:R3", "flatness", 0.0, 50.0)[0] == 0.03
    assert tolerances.tolerance("diameter:R3", "diameter", 20.0, 30.0)[0] == 0.1  # class f


@pytest.mark.parametrize(
    "text", ["[kinds]\nflatness = -1\n", '[general]\nlinear = "x"\n', "not toml ["]
)
def test_bad_tolerance_files_are_refused(tmp_path, text):
    path = tmp_path / "tol.toml"
    path.write_text(text)
    with pytest.raises(MeshError):
        read_tolerances(str(path))


def test_iso_14253_1_decisions():
    # sizes: |deviation| +- U against +- tolerance
    assert decide("diameter", 0.05, 0.02, 0.1) == "pass"
    assert decide("diameter", -0.09, 0.02, 0.1) == "undecided"
    assert decide("diameter", -0.13, 0.02, 0.1) == "fail"
    # zones: value +- U against the zone width
    assert decide("flatness", 0.05, 0.02, 0.1) == "pass"
    assert decide("flatness", 0.11, 0.02, 0.1) == "undecided"
    assert decide("flatness", 0.125, 0.02, 0.1) == "fail"


def test_a_measurement_with_U_over_the_tolerance_decides_nothing():
    # |deviation| - U > T would prove a failure, but U > T: not capable (ISO 22514-7)
    assert decide("minor_radius", 13.57, 11.37, 0.2) == "undecided"
    assert decide("torus_form", 0.138, 0.062, 0.05) == "undecided"
    assert decide("diameter", 0.5, 0.1, 0.1) == "fail"  # U equal to T still decides
