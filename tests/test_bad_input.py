"""Each kind of bad input stops `humantrack track` with one message naming what and where, and a
non-zero exit, before any tracking starts."""

from __future__ import annotations

import os
import re
import shutil

import cv2
import pytest
from track_helpers import TINY, small_sequence

from humantrack.cli import main


@pytest.fixture()
def seq(tmp_path):
    folder = tmp_path / "seq"
    shutil.copytree(small_sequence(), folder)
    return folder


def _track(seq, tmp_path, capsys, *extra):
    out = tmp_path / "out"
    code = main(["track", str(seq), "--out", str(out), "--no-record", *TINY, *extra])
    err = capsys.readouterr().err
    assert code == 1
    assert len([line for line in err.splitlines() if "error:" in line]) == 1, err
    assert not (out / "joints.csv").exists()  # stopped before any tracking
    return err


def test_missing_camera_video(seq, tmp_path, capsys):
    (seq / "video" / "C2.avi").unlink()
    err = _track(seq, tmp_path, capsys)
    assert "camera 'C2'" in err and "expected video/C2.avi" in err


def test_cameras_with_different_frame_counts(seq, tmp_path, capsys):
    path = seq / "video" / "C3.avi"
    cap = cv2.VideoCapture(str(path))
    frames = [cap.read()[1] for _ in range(3)]
    cap.release()
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 60.0, (w, h))
    for f in frames:
        writer.write(f)
    writer.release()
    err = _track(seq, tmp_path, capsys)
    assert "n_frames = 5" in err and "C3: 3" in err and "camera 'C3'" in err


def test_unreadable_frame(seq, tmp_path, capsys):
    path = seq / "video" / "C2.avi"
    os.truncate(path, path.stat().st_size // 2)
    err = _track(seq, tmp_path, capsys)
    assert "C2.avi" in err and "camera 'C2'" in err and "frame 4" in err
    assert "truncated or damaged" in err


def test_unreadable_image_in_an_image_folder(seq, tmp_path, capsys):
    (seq / "video" / "C4.avi").unlink()
    folder = seq / "images" / "C4"
    folder.mkdir(parents=True)
    for i in range(5):
        (folder / f"{i:06d}.png").write_bytes(b"" if i == 3 else _png(seq))
    err = _track(seq, tmp_path, capsys)
    assert "000003.png" in err and "camera 'C4'" in err and "frame 3" in err


def _png(seq) -> bytes:
    cap = cv2.VideoCapture(str(seq / "video" / "C1.avi"))
    ok, image = cap.read()
    cap.release()
    return cv2.imencode(".png", image)[1].tobytes()


def test_calibration_not_matching_the_video_size(seq, tmp_path, capsys):
    calib = seq / "calibration.toml"
    text = calib.read_text()
    calib.write_text(re.sub(r"size = \[656\.?0?, 490\.?0?\]", "size = [640, 480]", text, count=1))
    err = _track(seq, tmp_path, capsys)
    assert "656x490" in err and "640x480" in err and "camera 'C1'" in err


def test_unknown_config_key(seq, tmp_path, capsys):
    config = tmp_path / "my.toml"
    config.write_text("[tracker.apf]\npartcles = 100\n")
    err = _track(seq, tmp_path, capsys, "--config", str(config))
    assert "my.toml" in err and "tracker.apf.partcles" in err and "particles" in err


@pytest.mark.parametrize(
    ("setting", "expected"),
    [
        ("tracker.apf.particles=0", "'tracker.apf.particles': expected particles >= 1"),
        ("tracker.scale=3", "'tracker.scale': expected 1, 2 or 4"),
        (
            "silhouette.shadow.omega=1.5",
            "'silhouette.shadow.omega': expected a value in [0.0, 1.0]",
        ),
        ("output.jpeg_quality=0", "'output.jpeg_quality': expected a value in [1, 100]"),
        ("tracker.velocity_gain=fast", "'tracker.velocity_gain': expected a number"),
        ("run.silhouettes=best", "'run.silhouettes': expected one of improved, baseline"),
    ],
)
def test_value_out_of_range_or_of_the_wrong_type(seq, tmp_path, capsys, setting, expected):
    err = _track(seq, tmp_path, capsys, "--set", setting)
    assert expected in err


def test_no_start_state_and_no_person_to_start_from(seq, tmp_path, capsys):
    """Without groundtruth/states.csv and init_joints.csv the start is automatic; frames that
    show no one (the empty room) leave nothing to start from, and the message says both."""
    (seq / "groundtruth" / "states.csv").unlink()
    (seq / "init_joints.csv").unlink()
    for cam in ("C1", "C2", "C3", "C4"):
        cap = cv2.VideoCapture(str(seq / "background" / f"{cam}.avi"))
        ok, room = cap.read()
        cap.release()
        assert ok
        h, w = room.shape[:2]
        writer = cv2.VideoWriter(
            str(seq / "video" / f"{cam}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 60.0, (w, h)
        )
        for _ in range(5):
            writer.write(room)
        writer.release()
    err = _track(seq, tmp_path, capsys)
    assert "no first-frame state in groundtruth/states.csv and no init_joints.csv" in err
    assert "automatic start found no person in frame 0" in err


def test_start_state_without_a_body_shape(seq, tmp_path, capsys):
    (seq / "groundtruth" / "shape.toml").unlink()
    err = _track(seq, tmp_path, capsys)
    assert "groundtruth/shape.toml" in err and 'run.start = "joints"' in err and '"auto"' in err


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err  # no traceback
    return lines[0]


def test_an_output_folder_that_is_a_file(seq, tmp_path, capsys):
    out = tmp_path / "taken"
    out.write_text("not a folder")
    assert main(["track", str(seq), "--out", str(out), "--no-record", *TINY]) == 1
    assert _one_error_line(capsys) == (
        f"humantrack track: error: file {out}: the output folder is a file: expected a folder "
        "(or a new name)"
    )
    assert out.read_text() == "not a folder"


@pytest.mark.parametrize("where", ["folder", "inside a file"])
def test_config_out_that_cannot_be_written(tmp_path, capsys, where):
    if where == "folder":
        target = blocked = tmp_path / "folder"
        target.mkdir()
        reason = "Is a directory"
    else:
        blocked = tmp_path / "file"
        blocked.write_text("")
        target = blocked / "defaults.toml"
        reason = "File exists"
    assert main(["config", "--out", str(target)]) == 1
    assert _one_error_line(capsys) == f"humantrack config: error: {blocked}: {reason}"
    assert sorted(p.name for p in tmp_path.iterdir()) == [blocked.name]  # no temporary file left


def _edit_init_joints(seq, change) -> None:
    import pandas as pd

    path = seq / "init_joints.csv"
    change(pd.read_csv(path)).to_csv(path, index=False)


def test_init_joints_with_a_nan(seq, tmp_path, capsys):
    _edit_init_joints(seq, lambda t: t.assign(knee_l_z=float("nan")))
    err = _track(seq, tmp_path, capsys, "--set", "run.start=joints")
    assert "init_joints.csv" in err and "'knee_l_z'" in err and "nan" in err


def test_init_joints_missing_a_marker(seq, tmp_path, capsys):
    _edit_init_joints(seq, lambda t: t.drop(columns=["wrist_r_x", "wrist_r_y", "wrist_r_z"]))
    err = _track(seq, tmp_path, capsys, "--set", "run.start=joints")
    assert "init_joints.csv" in err and "missing column(s) wrist_r_x, wrist_r_y, wrist_r_z" in err


def test_init_joints_of_an_impossible_height(seq, tmp_path, capsys):
    """Markers in metres: the default start (no states) goes to them and refuses them."""
    (seq / "groundtruth" / "states.csv").unlink()

    def to_metres(table):
        columns = [c for c in table.columns if c != "frame"]
        table[columns] = table[columns] / 1000.0
        return table

    _edit_init_joints(seq, to_metres)
    err = _track(seq, tmp_path, capsys)
    assert "init_joints.csv" in err and "standing height of 2 mm" in err and "millimetres" in err


def test_init_joints_outside_every_view(seq, tmp_path, capsys):
    def under_the_floor(table):
        for c in table.columns:
            if c.endswith("_z"):
                table[c] = table[c] - 50_000.0
        return table

    _edit_init_joints(seq, under_the_floor)
    err = _track(seq, tmp_path, capsys, "--set", "run.start=joints")
    assert "init_joints.csv" in err and "no camera sees any of the markers (pelvis at (" in err


def test_start_from_joints_without_the_file(seq, tmp_path, capsys):
    (seq / "init_joints.csv").unlink()
    err = _track(seq, tmp_path, capsys, "--set", "run.start=joints")
    assert "init_joints.csv" in err and 'run.start = "joints" needs' in err
