"""Reading OptiTrack Motive CSV takes (:mod:`transboat_gym.sysid.motive`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from transboat_gym import labdata
from transboat_gym.dynamics.propulsion import command_to_force
from transboat_gym.sysid.manoeuvres import COLUMNS
from transboat_gym.sysid.motive import (
    commands_to_forces,
    parse_commands,
    parse_extension,
    read_motive_csv,
    tracked_frames,
    unflip_heading,
)

HEADER_LINES_N = 7
HEADER = [
    "Format Version,1.23,Take Name,Take synthetic,Capture Frame Rate,120.000000,"
    "Rotation Type,Quaternion,Length Units,Meters,Coordinate Space,Global",
    "",
    ",Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
    "Rigid Body,Marker,Marker,Marker",
    ",Name,OASES_USV,OASES_USV,OASES_USV,OASES_USV,OASES_USV,OASES_USV,OASES_USV,OASES_USV,"
    "OASES_USV:Marker1,OASES_USV:Marker1,OASES_USV:Marker1",
    ',ID,"1","1","1","1","1","1","1","1","2","2","2"',
    ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,"
    "Position,Position,Position",
    "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z",
]


def write_take(path: Path, t, x, y, psi, header=HEADER, gap_frame: int | None = None) -> Path:
    """A Motive export of a boat at ``(x, y, psi)`` in our frame: Y-up, bow = local +Z."""
    # our psi runs from X toward Z, the bow is local +Z: a rotation about Y by pi/2 - psi
    quat = Rotation.from_euler(
        "y", (math.pi / 2 - np.asarray(psi))[:, None]
    ).as_quat()  # x, y, z, w
    lines = list(header)
    for i, (ti, xi, yi, q) in enumerate(zip(t, x, y, quat, strict=True)):
        cells = [f"{v:.6f}" for v in (ti, *q, xi, 0.35, yi, 0.0012, xi, 0.4, yi)]
        if i == gap_frame:
            cells[5:8] = ["", "", ""]  # a frame Motive could not track
        lines.append(f"{i}," + ",".join(cells))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def take_dir(tmp_path: Path, ext="Extension_20", cmds="PWM1_0_PWM2_60_PWM3_0_PWM4_60") -> Path:
    return tmp_path / "Data" / "USV" / ext / "StraightLine" / "Forward" / cmds


def test_round_trip_of_pose_through_the_y_up_frame(tmp_path):
    t = np.arange(241) / 120.0
    x, y = 1.2 - 0.3 * t, -4.0 + 0.2 * t**2
    psi = 2.6 + 1.5 * t  # crosses +pi: the heading must come back unwrapped
    path = write_take(take_dir(tmp_path) / "Take 001.csv", t, x, y, psi, gap_frame=100)
    log = read_motive_csv(path)
    assert tuple(log) == COLUMNS
    keep = np.arange(len(t)) != 100
    assert len(log["t"]) == keep.sum()
    np.testing.assert_allclose(log["t"], t[keep], atol=1e-6)
    np.testing.assert_allclose(log["x"], x[keep], atol=1e-6)
    np.testing.assert_allclose(log["y"], y[keep], atol=1e-6)
    np.testing.assert_allclose(log["psi"], psi[keep], atol=1e-5)


def test_velocities_forces_and_expansion_from_the_folders(tmp_path):
    t = np.arange(361) / 120.0
    psi = np.full_like(t, 0.7)
    x, y = 0.3 * t * np.cos(0.7), 0.3 * t * np.sin(0.7)  # 0.3 m/s along the bow
    path = write_take(take_dir(tmp_path) / "Take 002.csv", t, x, y, psi)
    log = read_motive_csv(path)
    np.testing.assert_allclose(log["u"], 0.3, atol=1e-3)
    np.testing.assert_allclose(log["v"], 0.0, atol=1e-3)
    np.testing.assert_allclose(log["r"], 0.0, atol=1e-3)
    assert np.all(log["l"] == 0.2)
    assert np.all(log["f1"] == 0.0) and np.all(log["f3"] == 0.0)
    assert np.all(log["f2"] == float(command_to_force(60, 1)))
    assert log["f2"][0] > 0  # commands below 90 push forward
    # explicit arguments win over the folder names
    other = read_motive_csv(path, commands=(90, 0, 100, 0), l=0.5)
    assert np.all(other["l"] == 0.5) and np.all(other["f2"] == 0.0)
    assert other["f1"][0] == 0.0 and other["f3"][0] == float(command_to_force(100, 2))


def test_folder_name_parsing():
    assert parse_commands("PWM1_0_PWM2_50_PWM3_0_PWM4_65") == (0, 50, 0, 65)
    assert parse_commands("PWM1_0_PWM2_50_PWM3_0") is None
    assert parse_commands("Forward") is None
    assert parse_extension("Extension_0") == 0.0
    assert parse_extension("Extension_30") == pytest.approx(0.3)
    assert parse_extension("Extension_x") is None
    np.testing.assert_array_equal(commands_to_forces((0, 90, 0, 90)), 0.0)
    with pytest.raises(ValueError, match="4 thruster commands"):
        commands_to_forces((60, 60))


def test_missing_folder_information_is_a_value_error(tmp_path):
    t = np.arange(121) / 120.0
    path = write_take(tmp_path / "loose.csv", t, t, t, t)
    with pytest.raises(ValueError, match=r"loose\.csv.*PWM1_a"):
        read_motive_csv(path)
    with pytest.raises(ValueError, match=r"loose\.csv.*Extension_"):
        read_motive_csv(path, commands=(0, 60, 0, 60))
    assert len(read_motive_csv(path, commands=(0, 60, 0, 60), l=0.1)["t"]) == 121


def test_missing_columns_are_a_value_error_naming_the_file(tmp_path):
    t = np.arange(121) / 120.0
    header = [*HEADER[:-1], "Frame,Time (Seconds),X,Y,Z,X,Y,Z,W,,X,Y,Z"]
    path = write_take(take_dir(tmp_path) / "bad columns.csv", t, t, t, t, header=header)
    with pytest.raises(ValueError, match=r"bad columns\.csv.*quaternion"):
        read_motive_csv(path)
    header = [*HEADER[:5], ",,Position,Position,Position,Position,Position,Position,Position,x"]
    header.append(HEADER[-1])
    path = write_take(take_dir(tmp_path) / "not rigid.csv", t, t, t, t, header=header)
    with pytest.raises(ValueError, match=r"not rigid\.csv.*rigid-body"):
        read_motive_csv(path)


@pytest.mark.parametrize(
    "body",
    ["", "not a csv at all\n", "\n".join(HEADER) + "\n", "\n".join(HEADER) + "\n0,0.0,a,b\n"],
    ids=["empty", "garbage", "header-only", "truncated-frame"],
)
def test_corrupt_file_is_a_value_error_naming_the_file(tmp_path, body):
    path = take_dir(tmp_path) / "corrupt.csv"
    path.parent.mkdir(parents=True)
    path.write_text(body)
    with pytest.raises(ValueError, match=r"corrupt\.csv"):
        read_motive_csv(path)


def test_non_numeric_value_is_a_value_error_naming_the_line(tmp_path):
    t = np.arange(121) / 120.0
    path = write_take(take_dir(tmp_path) / "nan.csv", t, t, t, t)
    lines = path.read_text().splitlines()
    lines[20] = lines[20].replace(lines[20].split(",")[6], "1.0e", 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"nan\.csv: line 21 has a non-numeric value"):
        read_motive_csv(path)


@pytest.mark.labdata
def test_real_forward_take_moves_forward():
    if labdata.find_lab_data() is None:
        pytest.skip(
            "real TransBoat data not found: set TRANSBOAT_LAB_DATA or place "
            "shared/data/transboat-lab beside the checkout"
        )
    root = labdata.extract_lab_archive()
    takes = sorted((root / "Data" / "USV").glob("Extension_0/*/Forward/PWM*/*.csv"))
    assert takes, "no Forward take in the extracted usv-logs archive"
    log = read_motive_csv(takes[0])
    assert set(log) == set(COLUMNS) and np.all(log["l"] == 0.0)
    assert log["f2"][0] > 0 and log["f4"][0] > 0 and log["f1"][0] == 0.0
    second_half = log["t"] >= 0.5 * log["t"][-1]
    assert np.median(log["u"][second_half]) > 0.1
    assert abs(np.median(log["v"][second_half])) < np.median(log["u"][second_half])


def test_mis_tracked_frames_are_dropped_and_flips_undone(tmp_path):
    t = np.arange(601) / 120.0
    psi = 0.4 + 1.2 * t  # spinning at 1.2 rad/s
    x, y = 0.1 * t, -0.05 * t
    path = write_take(take_dir(tmp_path) / "Take glitch.csv", t, x, y, psi)
    lines = path.read_text().splitlines()
    flipped = psi.copy()
    flipped[200:260] += np.pi  # Motive solves the body turned half round for 0.5 s
    tilted = Rotation.from_euler("x", 0.8).as_quat()  # a mis-solved frame, tilted 46 deg
    for i in range(len(t)):
        cells = lines[HEADER_LINES_N + i].split(",")
        if 200 <= i < 260:
            q = Rotation.from_euler("y", math.pi / 2 - flipped[i]).as_quat()
            cells[2:6] = [f"{v:.6f}" for v in q]
        if i == 400:
            cells[2:6] = [f"{v:.6f}" for v in tilted]
        if i == 450:
            cells[6] = f"{x[i] + 0.4:.6f}"  # a position jump of 0.4 m in 1/120 s
        lines[HEADER_LINES_N + i] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    log = read_motive_csv(path)
    assert len(log["t"]) == len(t) - 2  # the tilted and the displaced frame
    keep = ~np.isin(np.arange(len(t)), [400, 450])
    np.testing.assert_allclose(log["psi"], psi[keep], atol=1e-5)
    np.testing.assert_allclose(log["r"], 1.2, atol=1e-3)


def test_tracking_helpers():
    t = np.arange(5) / 120.0
    eta = np.zeros((5, 3))
    eta[2, 0] = 0.5
    assert tracked_frames(t, eta).tolist() == [True, True, False, True, True]
    psi = np.array([0.0, 0.01, 0.02 + np.pi, 0.03 + np.pi, 0.04])
    np.testing.assert_allclose(unflip_heading(psi), [0.0, 0.01, 0.02, 0.03, 0.04], atol=1e-12)


@pytest.mark.parametrize("flip_quarters", [1, 2, -1])
def test_unflip_heading_takes_the_orientation_most_frames_agree_on(flip_quarters):
    """Two of the lab's takes start with a few frames solved turned by 90 resp. 180 deg and
    keep the other solution: the first frame is the wrong one there."""
    true = 0.3 + 0.01 * np.arange(200)
    psi = true.copy()
    psi[:3] += flip_quarters * 0.5 * np.pi  # the first three frames flipped
    psi[120:125] -= 0.5 * np.pi  # and a short flip later, as usual
    out = unflip_heading((psi + np.pi) % (2 * np.pi) - np.pi)
    wrapped = (out - true + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)
