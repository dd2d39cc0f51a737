"""The bundled Pose2Sim sample (frames of the balancing trial at the working size) converts and
tracks end to end, with its frames reduced again to a smaller working size."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from humantrack.camera import working_size
from humantrack.config import load_config, parse_override
from humantrack.io.convert import convert
from humantrack.io.tables import read_joints_csv
from humantrack.jobs.track import run_track


@pytest.fixture(scope="module")
def sample(data_dir, tmp_path_factory):
    folder = data_dir / "pose2sim-demo" / "balancing-720"
    if not folder.is_dir():
        pytest.fail(f"the bundled sample is missing: {folder}")
    return convert(folder, tmp_path_factory.mktemp("p2s") / "seq")


def test_the_sample_converts_at_its_working_size(sample):
    assert sample.camera_names == ("cam_01", "cam_02", "cam_03", "cam_04")
    assert max(max(c.size) for c in sample.cameras) == 720
    assert sample.n_frames >= 3


@pytest.mark.slow  # measured 29 s at a load average of 4 on 2 cores (492 s at 40)
def test_the_sample_tracks_three_frames_at_a_smaller_working_size(sample, tmp_path):
    config = load_config(
        None,
        [
            parse_override(s)
            for s in (
                "run.working_size=360",
                "run.max_frames=3",
                "run.start=auto",
                "tracker.apf.particles=20",
                "tracker.apf.layers=1",
                "tracker.fit_shape=false",
                "output.record=false",
            )
        ],
    )
    result = run_track(sample.root, tmp_path / "run", config, console=False)
    frames, joints = read_joints_csv(tmp_path / "run" / "joints.csv")
    assert list(frames) == [0, 1, 2]
    assert np.all(np.isfinite(joints))
    log = (tmp_path / "run" / "track.log").read_text()
    for cam in sample.cameras:
        w, h = cam.size  # 404 or 408 wide: the MPEG-4 writer keeps widths even
        sw, sh = working_size(cam.size, 360)
        assert sh == 360 and f"camera {cam.name}: frames {w}x{h}, working size {sw}x{sh}" in log
    assert tomllib.loads((tmp_path / "run" / "run.toml").read_text())["working_size"] == 360
    assert {"SilhouetteStage", "PersonRegionStage", "TrackerStage", "source"} <= set(
        result.stage_seconds
    )
