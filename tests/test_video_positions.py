"""Every video frame comes from the position it claims: a damaged packet is an error that
names the camera and the frame, never a camera silently out of sync."""

from __future__ import annotations

import shutil

import cv2
import pytest

from humantrack.errors import SequenceError
from humantrack.io.avi_index import avi_index_gap
from humantrack.io.frame_source import FrameSource


@pytest.fixture()
def damaged(tmp_path, data_dir):
    """A copy of the bundled test video with bytes 30000-70000 zeroed (frames 1-2's packets)."""
    good = tmp_path / "good.avi"
    shutil.copy(data_dir / "video" / "vtest_first120.avi", good)
    bad = tmp_path / "C2.avi"
    data = bytearray(good.read_bytes())
    data[30000:70000] = bytes(40000)
    bad.write_bytes(bytes(data))
    return good, bad


def test_the_decoder_alone_does_not_see_the_gap(damaged):
    """Why the index is read: OpenCV decodes the damaged copy without an error and counts
    positions and time stamps as if no frame were missing, yet one frame fewer comes out."""
    good, bad = damaged

    def decoded(path):
        cap = cv2.VideoCapture(str(path))
        n, positions = 0, []
        while cap.read()[0]:
            n += 1
            positions.append(cap.get(cv2.CAP_PROP_POS_FRAMES))
        cap.release()
        return n, positions

    n_good, _ = decoded(good)
    n_bad, positions = decoded(bad)
    assert n_bad < n_good
    assert positions == [float(i + 1) for i in range(n_bad)]


def test_the_index_finds_the_first_damaged_frame(damaged):
    good, bad = damaged
    assert avi_index_gap(good) is None
    frame, what = avi_index_gap(bad)
    assert frame == 1
    assert "00dc" in what


def test_a_damaged_video_is_refused_naming_the_camera_and_the_frame(damaged):
    good, bad = damaged
    FrameSource(good, "C2").check_readable()
    with pytest.raises(SequenceError) as err:
        FrameSource(bad, "C2").check_readable()
    message = str(err.value)
    assert "C2" in message and "frame 1" in message and "out of sync" in message


class _JumpingDecoder:
    """A stand-in for cv2.VideoCapture whose position or time stamp jumps after frame 2."""

    def __init__(self, jump_in: str) -> None:
        self.jump_in = jump_in
        self.frame = -1

    def read_next(self) -> None:
        self.frame += 1 if self.frame != 1 else 3

    def get(self, prop: int) -> float:
        if prop == cv2.CAP_PROP_POS_FRAMES:
            return float(self.frame + 1) if self.jump_in == "position" else 0.0
        return self.frame * 100.0 if self.jump_in == "time" else -1.0


@pytest.mark.parametrize("jump_in", ["position", "time"])
def test_a_decoder_that_jumps_is_an_error_at_the_frame(tmp_path, data_dir, jump_in):
    src = FrameSource(data_dir / "video" / "vtest_first120.avi", "C1")
    src.fps = 10.0
    cap = _JumpingDecoder(jump_in)
    offset = None
    for i in range(2):
        cap.read_next()
        offset = src._check_position(cap, i, offset)
    cap.read_next()
    with pytest.raises(SequenceError, match="frame 2 does not come from its position") as err:
        src._check_position(cap, 2, offset)
    assert "C1" in str(err.value)


def test_check_finds_the_damaged_camera(damaged, tmp_path):
    from humantrack.camera import look_at, write_calibration_toml
    from humantrack.io.sequence import SequenceInfo, write_sequence_info
    from humantrack.jobs.check import check_sequence

    good, bad = damaged
    root = tmp_path / "seq"
    (root / "video").mkdir(parents=True)
    shutil.copy(good, root / "video" / "C1.avi")
    shutil.copy(bad, root / "video" / "C2.avi")
    cams = [
        look_at(name, pos, [0.0, 0.0, 900.0], size=(768, 576), focal=700.0)
        for name, pos in (("C1", [4000.0, 0.0, 2000.0]), ("C2", [0.0, 4000.0, 2000.0]))
    ]
    write_calibration_toml(root / "calibration.toml", cams)
    write_sequence_info(root, SequenceInfo("damaged", 10.0, 120, ("C1", "C2")))
    report = check_sequence(root, overlays=False)
    assert not report.ok
    failed = [f for f in report.findings if f.level == "fail"]
    assert any(f.camera == "C2" and "frame 1" in f.message for f in failed), failed
    assert not any(f.camera == "C1" for f in failed)
