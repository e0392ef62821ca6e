"""Tool paths: circle, line, polyline, CSV and the --path text; shapes keep their geometry
and speed, start and end at rest; bad input is named."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from twolink_pin import InputError
from twolink_pin.task.paths import (
    ToolPath,
    arc_length,
    circle,
    line,
    parse_path,
    polyline,
    read_path,
)

DT, N = 2e-3, 1000
START = np.array([0.4, 0.1, 0.3])


def test_a_circle_is_one_loop_of_its_radius_at_its_speed_from_rest_to_rest() -> None:
    path = circle(START, 0.05, 0.25, N, DT)
    center = START - np.array([0.05, 0.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(path.position - center, axis=1), 0.05, atol=1e-12)
    np.testing.assert_allclose(path.position[[0, -1]], [START, START], atol=1e-12)
    np.testing.assert_allclose(path.position[:, 2], START[2], atol=1e-15)  # horizontal
    speed = path.speed()
    assert abs(speed.max() - 0.25) < 1e-3 and speed[0] < 1e-5 and speed[-1] < 1e-5
    length = np.sum(np.linalg.norm(np.diff(path.position, axis=0), axis=1))
    assert abs(length - 2 * math.pi * 0.05) < 1e-5


def test_a_given_center_and_normal_set_the_plane() -> None:
    path = circle(START, 0.03, 0.2, N, DT, center=START + np.array([0, 0, 0.03]), normal=(1, 0, 0))
    np.testing.assert_allclose(path.position[:, 0], START[0], atol=1e-12)
    dist = np.linalg.norm(path.position - (START + np.array([0, 0, 0.03])), axis=1)
    np.testing.assert_allclose(dist, 0.03, atol=1e-12)


def test_lines_and_polylines_go_straight_through_their_points() -> None:
    end = START + np.array([0.1, -0.05, 0.02])
    path = line(START, end, 0.2, N, DT)
    rel = path.position - START
    cross = np.cross(rel, end - START)
    assert np.max(np.abs(cross)) < 1e-12 and np.allclose(path.position[-1], end)
    points = np.array([START, START + np.array([0.1, 0, 0]), START + np.array([0.1, 0.1, 0])])
    poly = polyline(points, 0.3, N, DT)
    for p in points:
        assert np.min(np.linalg.norm(poly.position - p, axis=1)) < 1e-3
    assert abs(poly.speed().max() - 0.3) < 2e-3


def test_the_arc_length_rises_to_its_length_and_stays() -> None:
    s = arc_length(0.15, 0.1, N, DT)
    assert np.all(np.diff(s) >= -1e-12)  # never goes back
    assert abs(s[0]) <= 1e-12 and s[-1] == pytest.approx(0.15)
    short = arc_length(1e-3, 0.5, N, DT)  # never reaches the speed
    assert short[-1] == pytest.approx(1e-3) and np.max(np.diff(short)) / DT <= 0.5 + 1e-9


def test_a_csv_path_is_interpolated_with_its_orientation(tmp_path: Path) -> None:
    file = tmp_path / "p.csv"
    half = math.sqrt(0.5)
    file.write_text(f"t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0.1,0,0.2,0,0,{half},{half}\n")
    path = read_path(file, 500, DT)
    np.testing.assert_allclose(path.position[250], [0.05, 0.0, 0.1], atol=1e-12)
    np.testing.assert_allclose(path.position[-1], [0.1, 0.0, 0.2])  # held after the last row
    assert path.orientation is not None
    np.testing.assert_allclose(np.linalg.norm(path.orientation, axis=1), 1.0, atol=1e-12)
    assert parse_path(str(file), START, 500, DT).name == "p.csv"


def test_the_cli_text_makes_the_shapes() -> None:
    got = parse_path("circle:radius=0.05,speed=0.25,center=0.35,0.1,0.3", START, N, DT)
    np.testing.assert_allclose(got.position, circle(START, 0.05, 0.25, N, DT).position)
    end = parse_path("line:end=0.5,0.1,0.3,speed=0.1", START, N, DT)
    np.testing.assert_allclose(end.position[-1], [0.5, 0.1, 0.3])


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("square:side=1", r"--path: expected circle:radius=R,speed=V\[,center=x,y,z\]"),
        ("circle:radius=0.05", r"--path: circle: speed= is required"),
        ("circle:radius=0.05,speed=0.1,color=1", r"--path: circle: unknown key 'color'"),
        ("circle:radius=big,speed=0.1", r"--path: radius: expected numbers, got 'big'"),
        ("circle:radius=0.05,radius=0.1,speed=1", r"--path: radius given twice"),
        ("circle:radius=-1,speed=0.1", r"--path: radius: expected a number > 0 \[m\]"),
        ("circle:radius=0.5,speed=0.01", r"--path: the move takes .* s at 0.01 m/s .* longer "
                                         r"than the horizon 2 s"),
        ("line:end=1,2,speed=0.1", r"--path: end: expected finite values of shape \(3,\)"),
        ("circle:,radius=1", r"--path: expected key=value items, got '' in|speed= is required"),
    ],
)  # fmt: skip
def test_bad_path_texts_are_named(spec: str, message: str) -> None:
    with pytest.raises(InputError, match=message) as info:
        parse_path(spec, START, N, DT)
    assert info.value.argument == "--path"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x,y\n0,0,0\n", r"expected the columns t,x,y,z or t,x,y,z,qx,qy,qz,qw, got t,x,y"),
        ("t,x,y,z\n0,0,0,0\n1,0,zero,0\n", r"row 3: expected 4 numbers"),
        ("t,x,y,z\n0,0,0,0\n0,1,0,0\n", r"expected at least 2 rows with times increasing"),
        ("t,x,y,z\n0,0,0,0\n9,1,0,0\n", r"ends at 9 s, after the horizon 2 s"),
        ("", r"is empty"),
    ],
)
def test_bad_csv_files_are_named(tmp_path: Path, text: str, message: str) -> None:
    file = tmp_path / "bad.csv"
    file.write_text(text)
    with pytest.raises(InputError, match=message):
        read_path(file, N, DT)
    with pytest.raises(InputError, match=r"path: cannot read .*none.csv"):
        read_path(tmp_path / "none.csv", N, DT)


def test_a_path_record_checks_its_arrays() -> None:
    with pytest.raises(InputError, match=r"path: expected finite positions of shape \(N\+1, 3\)"):
        ToolPath(np.zeros((5, 2)), DT)
    with pytest.raises(InputError, match=r"the quaternion of sample 0 has norm 2"):
        ToolPath(np.zeros((3, 3)), DT, np.array([[0, 0, 0, 2.0]] * 3))
