"""`humantrack convert` round trips (HumanEva, anipose, EasyMocap into our format, read back with
Sequence) and `humantrack check` (overlays, pair table, units, sizes, cameras that see no one)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from layout_fixtures import (
    rig,
    write_anipose_folder,
    write_easymocap_folder,
    write_humaneva_subject,
    write_video,
)

from humantrack.camera import capture_centre, write_calibration_toml
from humantrack.cli import main
from humantrack.errors import SequenceError
from humantrack.io.convert import convert, open_any
from humantrack.io.sequence import Sequence
from humantrack.jobs.check import check_sequence, format_report


def _same(seq_a, seq_b, atol_px=0.0):
    assert seq_a.camera_names == seq_b.camera_names and seq_a.n_frames == seq_b.n_frames
    for a, b in zip(seq_a.cameras, seq_b.cameras, strict=True):
        assert a.size == b.size
        np.testing.assert_allclose(a.K, b.K, atol=1e-9)
        np.testing.assert_allclose(a.R, b.R, atol=1e-9)
        np.testing.assert_allclose(a.t, b.t, atol=1e-6)
    for fa, fb in zip(seq_a.frames(), seq_b.frames(), strict=True):
        for cam in seq_a.camera_names:
            diff = np.abs(fa.images[cam].astype(int) - fb.images[cam].astype(int)).mean()
            assert diff <= atol_px, (cam, fa.index, diff)


def test_convert_humaneva_round_trip(tmp_path):
    sub = write_humaneva_subject(tmp_path / "HumanEva_II", n_video=5)
    assert main(["convert", str(sub), str(tmp_path / "seq")]) == 0
    seq = Sequence(tmp_path / "seq")
    _same(open_any(sub), seq)  # whole videos are copied: identical frames
    truth = open_any(sub).ground_truth_joints()
    np.testing.assert_allclose(seq.ground_truth_joints()[1], truth[1], atol=1e-4)
    np.testing.assert_allclose(seq.init_joints(), truth[1][0], atol=1e-4)
    assert seq.background("C1") is not None
    assert seq.info.source["trial"] == "Combo_1"
    assert not (tmp_path / "seq.partial").exists()


def test_convert_humaneva_range_reencodes(tmp_path):
    sub = write_humaneva_subject(tmp_path, n_video=5)
    seq = convert(sub, tmp_path / "part", frames=(1, 4))
    assert seq.n_frames == 3
    _same(open_any(sub, frames=(1, 4)), seq, atol_px=3.0)  # MJPG at quality 95
    lossless = convert(sub, tmp_path / "png", frames=(1, 4), images=True)
    _same(open_any(sub, frames=(1, 4)), lossless)
    assert (tmp_path / "png" / "images" / "C1" / "000002.png").is_file()


def test_convert_peers_round_trip(tmp_path):
    write_anipose_folder(tmp_path / "ani")
    _same(open_any(tmp_path / "ani"), convert(tmp_path / "ani", tmp_path / "a"))
    write_easymocap_folder(tmp_path / "ezm", images=True)
    out = convert(tmp_path / "ezm", tmp_path / "e", "easymocap")
    _same(open_any(tmp_path / "ezm"), out)
    assert out.sources["01"].kind == "images"


def test_convert_refuses_existing_and_unknown(tmp_path, capsys):
    write_anipose_folder(tmp_path / "ani")
    (tmp_path / "dst").mkdir()
    with pytest.raises(SequenceError, match="already exists"):
        convert(tmp_path / "ani", tmp_path / "dst")
    assert main(["convert", str(tmp_path / "ani"), str(tmp_path / "dst"), "--force"]) == 0
    (tmp_path / "empty").mkdir()
    assert main(["convert", str(tmp_path / "empty"), str(tmp_path / "x")]) == 1
    assert "cannot tell the layout" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.partial").exists()


def _sequence(tmp_path):
    sub = write_humaneva_subject(tmp_path / "src", n_video=5)
    convert(sub, tmp_path / "seq")
    return tmp_path / "seq"


def test_check_good_sequence_writes_overlays(tmp_path, capsys):
    root = _sequence(tmp_path)
    assert (
        main(["check", str(root), "--out", str(tmp_path / "ov"), "--rrd", str(tmp_path / "c.rrd")])
        == 0
    )
    text = capsys.readouterr().out
    assert "C1 - C2" in text and "result: ok" in text
    overlay = cv2.imread(str(tmp_path / "ov" / "C2_check.png"))
    assert overlay.shape == (48, 64, 3)
    assert (tmp_path / "c.rrd").stat().st_size > 0
    report = check_sequence(root)
    np.testing.assert_allclose(report.centre, [0, 0, 900], atol=1e-6)
    assert all(c.foreground_share > 0.05 for c in report.cameras)
    pair = report.pairs[0]
    assert pair[2] == pytest.approx(3000 * np.sqrt(3), rel=1e-6) and 90 < pair[3] < 110


def test_check_flags_metres_and_kilometres(tmp_path):
    root = _sequence(tmp_path)
    write_calibration_toml(root / "calibration.toml", rig(scale_mm=0.001))
    report = check_sequence(root)
    assert not report.ok
    assert "millimetres apart" in format_report(report)
    write_calibration_toml(root / "calibration.toml", rig(scale_mm=1000.0))
    assert "km apart" in format_report(check_sequence(root))


def test_check_size_mismatch_and_no_person(tmp_path, capsys):
    root = _sequence(tmp_path)
    write_video(root / "video" / "C3.avi", 5, person=False)
    report = check_sequence(root)
    bad = [f for f in report.findings if f.level == "fail"]
    assert [f.camera for f in bad] == ["C3"] and "sees no person" in bad[0].message
    write_video(root / "video" / "C2.avi", 5, size=(80, 48))
    assert main(["check", str(root)]) == 1
    assert "camera C2: frames are 80x48 but the calibration says 64x48" in capsys.readouterr().out


def test_capture_centre_single_camera():
    cam = rig(("C1",))[0]
    np.testing.assert_allclose(capture_centre([cam]), cam.center + 3000 * cam.optical_axis)
