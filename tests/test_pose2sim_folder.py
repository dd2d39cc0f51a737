"""Pose2Sim trial folders as they are: the session's calibration (TOML or Qualisys .qca.txt),
cameras paired with videos in sorted order when the names differ, and frames a little smaller
than calibrated (a codec's cropping) accepted with a warning."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from layout_fixtures import SIZE, write_pose2sim_session, write_video

from humantrack.camera import write_calibration_toml
from humantrack.cli import main
from humantrack.errors import CalibrationError, SequenceError
from humantrack.io.convert import convert
from humantrack.io.peer_frames import natural_key, pair_sources
from humantrack.io.peers import open_peer_folder


def _same_cameras(found, expected):
    for a, b in zip(found, expected, strict=True):
        assert a.name == b.name
        np.testing.assert_allclose(a.K, b.K, atol=1e-9)
        np.testing.assert_allclose(a.R, b.R, atol=1e-9)
        np.testing.assert_allclose(a.t, b.t, atol=1e-6)


def test_trial_finds_the_session_calibration_and_pairs_in_sorted_order(tmp_path, caplog):
    cams = write_pose2sim_session(tmp_path)
    with caplog.at_level(logging.INFO, logger="humantrack"):
        seq = open_peer_folder(tmp_path / "balancing")
    assert seq.info.source["calibration"] == str(tmp_path / "calibration" / "Calib.toml")
    assert seq.info.source["length_unit_mm"] == 1000.0
    assert {c: s.path.name for c, s in seq.sources.items()} == {
        "cam_01": "cam01.avi",
        "cam_02": "cam02.avi",
        "cam_03": "cam03.avi",
    }
    assert seq.info.source["pairing"].startswith("sorted order: cam_01 = cam01.avi")
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any(
        "paired them in sorted order" in m and "camera cam_02 <- cam02.avi" in m for m in warned
    )
    _same_cameras(seq.cameras, cams)
    assert seq.n_frames == 3


def test_pose2sims_config_files_are_not_calibrations(tmp_path):
    write_pose2sim_session(tmp_path)
    for where in (tmp_path, tmp_path / "balancing"):
        (where / "Config.toml").write_text("[project]\nframe_rate = 60\n")
    seq = open_peer_folder(tmp_path / "balancing")
    assert seq.info.source["calibration"] == str(tmp_path / "calibration" / "Calib.toml")


def test_sorted_order_compares_numbers_as_numbers(tmp_path):
    for name in ("cam2.avi", "cam10.avi", "cam1.avi"):
        write_video(tmp_path / "videos" / name, 2)
    where, how = pair_sources(tmp_path, ["c_10", "c_01", "c_02"])
    assert how == "sorted order"
    assert {c: p.name for c, p in where.items()} == {
        "c_10": "cam10.avi",
        "c_01": "cam1.avi",
        "c_02": "cam2.avi",
    }
    assert list(where) == ["c_10", "c_01", "c_02"]  # the calibration's order is kept
    assert sorted(["a10", "a9", "a1"], key=natural_key) == ["a1", "a9", "a10"]


def test_names_win_and_sorted_order_never_contradicts_them(tmp_path, caplog):
    for name in ("vid-camB.avi", "vid-camA.avi"):
        write_video(tmp_path / "ok" / "videos" / name, 2)
    with caplog.at_level(logging.INFO, logger="humantrack"):
        where, how = pair_sources(tmp_path / "ok", ["B", "A"])
    assert how == "by name" and where["B"].name == "vid-camB.avi"
    assert "by name: B = vid-camB.avi, A = vid-camA.avi" in caplog.text
    # B matches by name; sorted order would give A vid-camB.avi: refused, naming the odd file.
    for name in ("vid-camB.avi", "zzz.avi"):
        write_video(tmp_path / "bad" / "videos" / name, 2)
    with pytest.raises(SequenceError, match="zzz.avi matches no camera of the calibration"):
        pair_sources(tmp_path / "bad", ["A", "B"])
    # As many sources as cameras is needed to pair by order.
    write_video(tmp_path / "bad" / "videos" / "yyy.avi", 2)
    with pytest.raises(SequenceError, match="matches no camera"):
        pair_sources(tmp_path / "bad", ["A", "B"])


def test_session_folder_is_refused_with_its_trials(tmp_path):
    write_pose2sim_session(tmp_path)
    write_video(tmp_path / "static" / "videos" / "cam01.avi", 2)
    with pytest.raises(SequenceError, match=r"session folder: convert one of its trials \(bal"):
        open_peer_folder(tmp_path)


def test_frames_a_codec_block_short_are_taken_as_cropped(tmp_path, caplog):
    w, h = SIZE
    sizes = {"cam01.avi": (w - 8, h), "cam03.avi": (w - 8, h - 14)}
    cams = write_pose2sim_session(tmp_path, sizes=sizes)
    with caplog.at_level(logging.WARNING, logger="humantrack"):
        seq = convert(tmp_path / "balancing", tmp_path / "seq")
    assert [c.size for c in seq.cameras] == [(w - 8, h), (w, h), (w - 8, h - 14)]
    for a, b in zip(seq.cameras, cams, strict=True):
        np.testing.assert_allclose(a.K, b.K, atol=1e-9)  # the principal point is unchanged
    notes = [r.getMessage() for r in caplog.records if "frames are" in r.getMessage()]
    first = next(m for m in notes if "camera cam_01" in m)
    assert "8 columns on the right were cropped off" in first and "rows" not in first
    assert f"principal point stays at ({cams[0].K[0, 2]:.2f}, {cams[0].K[1, 2]:.2f}) px" in first
    third = next(m for m in notes if "camera cam_03" in m)
    assert "8 columns on the right and 14 rows at the bottom were cropped off" in third
    assert not any("camera cam_02" in m for m in notes)
    assert "cam_03" in seq.info.source["sizes"] and next(seq.frames()).images["cam_01"].shape == (
        h,
        w - 8,
        3,
    )


@pytest.mark.parametrize(
    ("size", "missing"),
    [
        ((SIZE[0] - 16, SIZE[1]), "16 columns and 0 rows"),
        ((SIZE[0], SIZE[1] - 20), "0 columns and 20 rows"),
    ],
)
def test_a_larger_size_mismatch_stays_an_error(tmp_path, size, missing):
    write_pose2sim_session(tmp_path, sizes={"cam02.avi": size})
    with pytest.raises(SequenceError, match=f"calibration says 64x48: {missing} are missing") as e:
        open_peer_folder(tmp_path / "balancing")
    assert e.value.camera == "cam_02" and e.value.path.name == "cam02.avi"
    assert f"frames are {size[0]}x{size[1]}" in str(e.value)


def test_qualisys_calibration_of_the_session(tmp_path, capsys):
    cams = write_pose2sim_session(tmp_path, qca=True)
    seq = open_peer_folder(tmp_path / "balancing")
    assert seq.info.source["calibration"].endswith("Calib.qca.txt")
    assert seq.info.source["length_unit"].startswith("mm (Qualisys")
    _same_cameras(seq.cameras, cams)
    with pytest.raises(CalibrationError, match="Qualisys calibration is in millimetres"):
        open_peer_folder(tmp_path / "balancing", length_unit_mm=1000.0)
    # With Pose2Sim's TOML beside it, the TOML is read (Pose2Sim triangulates with it).
    write_calibration_toml(tmp_path / "calibration" / "Calib.toml", cams, length_unit_mm=1000.0)
    assert open_peer_folder(tmp_path / "balancing").info.source["calibration"].endswith(".toml")
    assert main(["convert", str(tmp_path / "balancing"), str(tmp_path / "out")]) == 0
    assert "3 frames x 3 cameras (cam_01, cam_02, cam_03)" in capsys.readouterr().out
