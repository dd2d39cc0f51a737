"""The working size: frames reduced once at read time, with the intrinsics scaled to match."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from humantrack.camera import (
    camera_at_size,
    humaneva_like_rig,
    look_at,
    resize_frame,
    working_size,
)
from humantrack.errors import InputError


def _portrait_camera():
    return look_at(
        "portrait",
        [3000.0, -2500.0, 1400.0],
        [0.0, 0.0, 900.0],
        size=(1088, 1920),
        focal=(1650.0, 1652.0),
        principal_point=(541.3, 961.7),
        skew=0.4,
        dist=(-0.12, 0.05, 0.001, -0.0007, 0.0),
    )


def test_working_size_keeps_small_frames_and_reduces_large_ones():
    assert working_size((656, 490), 720) == (656, 490)
    assert working_size((1088, 1920), 0) == (1088, 1920)
    assert working_size((1088, 1920), 720) == (408, 720)
    assert working_size((1920, 1080), 960) == (960, 540)
    with pytest.raises(InputError):
        working_size((1088, 1920), -1)


def test_the_scaled_camera_projects_where_the_full_projection_lands_after_resizing():
    cam = _portrait_camera()
    small = camera_at_size(cam, working_size(cam.size, 720))
    rng = np.random.default_rng(3)
    X = rng.uniform([-600.0, -600.0, 0.0], [600.0, 600.0, 1900.0], size=(200, 3))
    full = cam.project(X)
    sx, sy = small.width / cam.width, small.height / cam.height
    expected = np.stack([(full[:, 0] + 0.5) * sx - 0.5, (full[:, 1] + 0.5) * sy - 0.5], axis=1)
    np.testing.assert_allclose(small.project(X), expected, atol=1e-9)
    np.testing.assert_array_equal(small.dist, cam.dist)
    np.testing.assert_array_equal(small.R, cam.R)
    assert camera_at_size(cam, cam.size) is cam


def test_a_resized_frame_puts_a_bright_spot_where_the_scaled_camera_projects_it():
    cam = humaneva_like_rig()[0]
    small = camera_at_size(cam, (328, 245))
    u, v = 301.5, 207.5  # the centre of the 4 x 4 block of columns 300-303, rows 206-209
    image = np.zeros((cam.height, cam.width), np.float32)
    image[206:210, 300:304] = 1.0
    reduced = resize_frame(image, small.size)
    rows, cols = np.nonzero(reduced > 0)
    w = reduced[rows, cols]
    centre = (np.sum(cols * w) / w.sum(), np.sum(rows * w) / w.sum())
    sx, sy = small.width / cam.width, small.height / cam.height
    assert centre == pytest.approx(((u + 0.5) * sx - 0.5, (v + 0.5) * sy - 0.5), abs=1e-6)


def _video_sequence(tmp_path, data_dir):
    """A 3-frame, one-camera sequence folder of 768 x 576 MJPG video; returns its root."""
    from humantrack.camera import write_calibration_toml
    from humantrack.io.sequence import SequenceInfo, write_sequence_info

    src = data_dir / "video" / "vtest_first120.avi"
    root = tmp_path / "seq"
    (root / "video").mkdir(parents=True)
    cap = cv2.VideoCapture(str(src))
    writer = cv2.VideoWriter(
        str(root / "video" / "A.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (768, 576)
    )
    for _ in range(3):
        writer.write(cap.read()[1])
    writer.release()
    cap.release()
    cam = look_at("A", [4000.0, 0.0, 1500.0], [0.0, 0.0, 900.0], size=(768, 576), focal=900.0)
    write_calibration_toml(root / "calibration.toml", [cam])
    write_sequence_info(root, SequenceInfo("tiny", 10.0, 3, ("A",)))
    return root


def test_a_sequence_reads_its_frames_at_the_working_size(tmp_path, data_dir):
    from humantrack.io.sequence import Sequence

    root = _video_sequence(tmp_path, data_dir)
    seq = Sequence(root, working_size=384)
    assert seq.working_sizes() == {"A": ((768, 576), (384, 288))}
    assert seq.cameras[0].size == (384, 288) and seq.full_cameras[0].size == (768, 576)
    small = [f.images["A"] for f in seq.frames()]
    full = [f.images["A"] for f in seq.full_frames()]
    assert [im.shape for im in small] == [(288, 384, 3)] * 3
    assert [im.shape for im in full] == [(576, 768, 3)] * 3
    np.testing.assert_array_equal(small[1], resize_frame(full[1], (384, 288)))
    shutil.rmtree(root)


def test_frames_with_full_decodes_each_frame_once_and_reduces_it(tmp_path, data_dir, monkeypatch):
    from humantrack.io import frame_source
    from humantrack.io.sequence import Sequence

    root = _video_sequence(tmp_path, data_dir)
    seq = Sequence(root, working_size=384)
    small = [f.images["A"] for f in seq.frames()]
    full = [f.images["A"] for f in seq.full_frames()]
    decoded = []
    to_rgb = frame_source._to_rgb
    monkeypatch.setattr(frame_source, "_to_rgb", lambda im: decoded.append(1) or to_rgb(im))
    both = list(seq.frames_with_full(1, 3))
    assert len(decoded) == 2  # one decode per frame, not one per size
    assert [f.index for f in both] == [1, 2]
    for f in both:
        np.testing.assert_array_equal(f.images["A"], small[f.index])
        np.testing.assert_array_equal(f.full_images["A"], full[f.index])
    # frames kept at their own size have no separate full-size frame
    same = list(Sequence(root, working_size=0).frames_with_full(0, 2))
    assert [f.full_images for f in same] == [{}, {}]
    np.testing.assert_array_equal(same[0].images["A"], full[0])
    shutil.rmtree(root)


def test_to_rgb_gives_the_bytes_of_the_reversed_channels(rng):
    """cv2.cvtColor (fast) gives what reversing the channel axis and copying gave."""
    from humantrack.io.frame_source import _to_rgb

    bgr = rng.integers(0, 256, (37, 53, 3), dtype=np.uint8)
    bgra = rng.integers(0, 256, (37, 53, 4), dtype=np.uint8)
    grey = rng.integers(0, 256, (37, 53), dtype=np.uint8)
    for image, want in (
        (bgr, bgr[:, :, ::-1]),
        (bgra, bgra[:, :, 2::-1]),
        (grey, np.repeat(grey[:, :, None], 3, axis=2)),
        (bgr[:, ::2], bgr[:, ::2, ::-1]),  # not contiguous
    ):
        got = _to_rgb(image)
        assert got.flags.c_contiguous and got.dtype == np.uint8
        np.testing.assert_array_equal(got, want)


def test_frames_with_a_step_and_frames_at_skip_the_conversion_not_the_frames(
    tmp_path, data_dir, monkeypatch
):
    """Every step-th frame, or the frames at given indices, equal those of the whole stream;
    the frames between are decoded (grabbed) but not converted to RGB."""
    from humantrack.io import frame_source
    from humantrack.io.sequence import Sequence

    root = _video_sequence(tmp_path, data_dir)
    seq = Sequence(root, working_size=384)
    every = [f.images["A"] for f in seq.frames()]
    converted = []
    to_rgb = frame_source._to_rgb
    monkeypatch.setattr(frame_source, "_to_rgb", lambda im: converted.append(1) or to_rgb(im))
    stepped = list(seq.frames(0, None, step=2))
    assert [f.index for f in stepped] == [0, 2] and len(converted) == 2
    for f in stepped:
        np.testing.assert_array_equal(f.images["A"], every[f.index])
    converted.clear()
    picked = list(seq.sources["A"].frames_at([1, 2, 7]))
    assert [i for i, _ in picked] == [1, 2] and len(converted) == 2
    for i, image in picked:
        np.testing.assert_array_equal(image, every[i])
    with pytest.raises(InputError):
        list(seq.frames(0, None, step=0))
    shutil.rmtree(root)
