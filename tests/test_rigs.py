"""The benchmark rigs of humantrack.camera.rig: each is what its name says, films the walk's
path, and reads back from a calibration file as it was written."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.camera import read_calibration_toml
from humantrack.camera.calibration_io import write_calibration_toml
from humantrack.camera.rig import (
    _PATH_VOLUME_MM,
    BENCHMARK_RIGS,
    DESIGN_VOLUME_MM,
    _volume_surface,
    benchmark_rig,
    humaneva_like_rig,
    look_at,
)
from humantrack.errors import CalibrationError


def _in_view(camera, volume) -> float:
    """Share of the probe volume's surface points at least 5 px inside the image."""
    uv, depth = camera.project(_volume_surface(volume), return_depth=True)
    return float(np.mean((depth > 0) & camera.in_image(uv, margin=5.0)))


@pytest.mark.parametrize("name", list(BENCHMARK_RIGS))
def test_every_rig_has_even_image_sizes_and_is_the_same_every_call(name):
    rig = benchmark_rig(name)
    assert all(c.width % 2 == 0 and c.height % 2 == 0 for c in rig)
    again = benchmark_rig(name)
    assert all(
        np.array_equal(a.K, b.K) and np.array_equal(a.R, b.R)
        for a, b in zip(rig, again, strict=True)
    )


def test_three_cameras_front_back_and_side_show_the_walks_path():
    rig = benchmark_rig("three_cameras")
    assert [(c.width, c.height) for c in rig] == [(640, 480)] * 3
    # In front of the walk (+x), behind it, and beside it.
    assert np.allclose([c.center[:2] for c in rig], [[4300, 0], [-4300, 0], [0, 4300]])
    assert all(_in_view(c, _PATH_VOLUME_MM) == 1.0 for c in rig)
    # The focal length is the largest that does: 2 px more and the volume leaves the image.
    bigger = [c.fx + 2.0 for c in rig]
    for cam, fx in zip(rig, bigger, strict=True):
        wider = look_at(cam.name, cam.center, (0, 0, 900), size=(640, 480), focal=fx, dist=cam.dist)
        assert _in_view(wider, _PATH_VOLUME_MM) < 1.0


def test_uneven_heights_and_the_distorted_lens():
    heights = sorted(c.center[2] for c in benchmark_rig("uneven_heights"))
    assert np.allclose(heights, [900.0, 1600.0, 2600.0, 3400.0])
    assert all(_in_view(c, DESIGN_VOLUME_MM) == 1.0 for c in benchmark_rig("uneven_heights"))
    lens = benchmark_rig("distorted_lens")
    assert lens[1].dist[:2].tolist() == [-0.32, 0.06]
    assert _in_view(lens[1], DESIGN_VOLUME_MM) == 1.0
    ring = humaneva_like_rig()
    assert all(np.array_equal(a.K, b.K) for a, b in zip(lens[::2], ring[::2], strict=True))


def test_off_centre_aims_one_camera_past_the_capture_centre():
    rig, ring = benchmark_rig("off_centre"), humaneva_like_rig()
    c3 = rig[2]
    # Its axis passes 2.3 m from the point the ring aims at; the centre is near the image edge.
    to_target = np.array([0.0, 0.0, 900.0]) - c3.center
    miss = np.linalg.norm(to_target - (to_target @ c3.optical_axis) * c3.optical_axis)
    assert 2000.0 < miss < 2400.0
    u = c3.project(np.array([[0.0, 0.0, 900.0]]))[0, 0]
    assert u < 0.25 * c3.width
    assert np.allclose(c3.center, ring[2].center) and c3.fx == ring[2].fx


def test_rigs_read_back_from_a_calibration_file(tmp_path):
    for name in BENCHMARK_RIGS:
        path = tmp_path / f"{name}.toml"
        write_calibration_toml(path, benchmark_rig(name))
        back = read_calibration_toml(path)
        for a, b in zip(benchmark_rig(name), back, strict=True):
            assert np.allclose(a.K, b.K) and np.allclose(a.dist, b.dist)
            assert np.allclose(a.center, b.center, atol=1e-6)


def test_an_unknown_rig_is_named_in_the_message():
    with pytest.raises(
        CalibrationError, match="unknown rig 'five_cameras'; expected one of three_cameras"
    ):
        benchmark_rig("five_cameras")
