"""Peer folders: EasyMocap intri.yml/extri.yml, anipose and Pose2Sim TOML with per-camera videos,
camera-to-video matching, units, and the bad inputs (a camera missing from the calibration,
frame counts that disagree, missing keys)."""

from __future__ import annotations

import numpy as np
import pytest
from layout_fixtures import rig, write_anipose_folder, write_easymocap_folder, write_video

from humantrack.camera import write_calibration_toml
from humantrack.errors import CalibrationError, SequenceError
from humantrack.io.peers import match_sources, open_peer_folder, read_easymocap_calibration


def _same_cameras(found, expected, atol=1e-6):
    assert [c.name for c in found] == [c.name for c in expected]
    for a, b in zip(found, expected, strict=True):
        assert a.size == b.size
        np.testing.assert_allclose(a.K, b.K, atol=atol)
        np.testing.assert_allclose(a.dist, b.dist, atol=atol)
        np.testing.assert_allclose(a.R, b.R, atol=1e-9)
        np.testing.assert_allclose(a.t, b.t, atol=1e-6)


def test_easymocap_yaml_reads_back(tmp_path):
    cams = write_easymocap_folder(tmp_path, ("01", "02", "03"))
    found = read_easymocap_calibration(
        tmp_path / "intri.yml", tmp_path / "extri.yml", {c.name: c.size for c in cams}
    )
    _same_cameras(found, cams)


def test_easymocap_folder_of_images(tmp_path):
    cams = write_easymocap_folder(tmp_path, ("01", "02"), n=3, images=True)
    seq = open_peer_folder(tmp_path)
    assert seq.info.source["format"] == "easymocap"
    assert seq.n_frames == 3 and seq.camera_names == ("01", "02")
    _same_cameras(seq.cameras, cams)
    assert {s.kind for s in seq.sources.values()} == {"images"}


def test_easymocap_missing_translation(tmp_path):
    write_easymocap_folder(tmp_path, ("01", "02"))
    text = (tmp_path / "extri.yml").read_text()
    start = text.index("T_02")
    (tmp_path / "extri.yml").write_text(text[:start])
    with pytest.raises(CalibrationError, match="expected a 3x1 translation T_02") as err:
        open_peer_folder(tmp_path)
    assert err.value.camera == "02" and err.value.path.name == "extri.yml"


def test_anipose_folder_matches_vid_cam_names(tmp_path):
    cams = write_anipose_folder(tmp_path, ("A", "B", "C"))
    seq = open_peer_folder(tmp_path)
    assert seq.info.source["format"] == "anipose"
    assert {c: s.path.name for c, s in seq.sources.items()} == {
        "A": "vid-camA.avi",
        "B": "vid-camB.avi",
        "C": "vid-camC.avi",
    }
    _same_cameras(seq.cameras, cams)
    assert seq.n_frames == 4
    assert next(seq.frames()).images["B"].shape == (48, 64, 3)


def test_pose2sim_metres_auto_and_explicit(tmp_path):
    cams = write_anipose_folder(tmp_path, ("A", "B"), unit_mm=1000.0)  # Pose2Sim: metres
    seq = open_peer_folder(tmp_path)
    assert seq.info.source["length_unit"].startswith("m (auto")
    _same_cameras(seq.cameras, cams)
    raw = open_peer_folder(tmp_path, length_unit_mm=1.0)
    np.testing.assert_allclose(raw.cameras[0].t, cams[0].t / 1000.0)


def test_toml_missing_a_camera(tmp_path):
    cams = write_anipose_folder(tmp_path, ("A", "B", "C"))
    write_calibration_toml(tmp_path / "calibration" / "calibration.toml", cams[:2])
    with pytest.raises(SequenceError, match="vid-camC.avi matches no camera.*cameras: A, B"):
        open_peer_folder(tmp_path)


def test_video_frame_counts_disagree(tmp_path):
    write_anipose_folder(tmp_path, ("A", "B", "C"), n=4)
    write_video(tmp_path / "videos-raw" / "vid-camB.avi", 3)
    with pytest.raises(SequenceError, match="same number of frames; found A: 4, B: 3, C: 4") as e:
        open_peer_folder(tmp_path)
    assert e.value.camera == "B" and e.value.path.name == "vid-camB.avi"


def test_frame_size_against_calibration(tmp_path):
    write_anipose_folder(tmp_path, ("A", "B"))
    write_video(tmp_path / "videos-raw" / "vid-camA.avi", 4, size=(80, 48))
    with pytest.raises(SequenceError, match="frames are 80x48 but the calibration says 64x48"):
        open_peer_folder(tmp_path)


def test_ambiguous_and_missing_sources(tmp_path):
    write_video(tmp_path / "videos" / "cam_A.avi", 2)
    write_video(tmp_path / "videos" / "vid-camA.avi", 2)
    with pytest.raises(SequenceError, match="several frame sources match camera A"):
        match_sources(tmp_path, ["A"])
    with pytest.raises(SequenceError, match="no videos or image folders"):
        match_sources(tmp_path / "nothing", ["A"])


def test_no_calibration(tmp_path):
    write_video(tmp_path / "videos" / "A.avi", 2)
    with pytest.raises(SequenceError, match="not a known layout"):
        open_peer_folder(tmp_path)
    assert rig()[0].name == "C1"
