"""The automatic start's body size: the subject's given height, the visual hull's, and a hull no
person can have. On silhouettes drawn from a known body (no studio rendering), with a quick
search: the body's size, not the pose, is what these tests check."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body import BodyShape
from humantrack.body.kinematics import lowest_points, markers, rest_height
from humantrack.body.layout import MARKER_NAMES, N_DOF
from humantrack.body.shape import WINTER_STATURE_RATIOS, shape_from_stature
from humantrack.camera import humaneva_like_rig
from humantrack.config import ConfigError, load_config, parse_override
from humantrack.errors import InputError
from humantrack.render.rasterize import render_labels
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.auto_start import AutoStartConfig, auto_start, default_shape, pose_state

RIG = humaneva_like_rig()
QUICK = AutoStartConfig(
    yaws=4, keep=1, refine_runs=1, refine=APFConfig(layers=2, particles=20), fit_radii=False
)


def _silhouettes(stature: float) -> list[np.ndarray]:
    """Full-size masks of the default body scaled to ``stature``, standing on the floor."""
    shape = default_shape(stature)
    state = pose_state("standing", yaw=0.3)
    state[2] -= lowest_points(state[None], shape)[0]
    return [render_labels(state[None], shape, cam, 1)[0] > 0 for cam in RIG]


@pytest.fixture(scope="module")
def person():
    return _silhouettes(1700.0)


def test_the_hulls_height_sizes_the_default_body(person):
    found = auto_start(None, RIG, person, 4, np.random.default_rng(0), QUICK)
    # Measured: the hull of a 1700 mm body is 1720 mm tall (40 mm voxels).
    assert found.stature_source == "hull" and found.stature == found.hull.height
    assert 1650.0 < found.hull.height < 1780.0
    assert found.shape.allclose(default_shape(found.hull.height))


def test_a_given_height_sizes_the_default_body_instead_of_the_hull(person):
    found = auto_start(None, RIG, person, 4, np.random.default_rng(0), QUICK, height_mm=1550.0)
    assert found.stature_source == "height" and found.stature == 1550.0
    assert found.shape.allclose(default_shape(1550.0))
    assert abs(found.hull.height - 1550.0) > 100.0  # the hull said otherwise


def test_subject_height_is_a_setting():
    config = load_config(overrides=[parse_override("subject.height_mm=1650")])
    assert config.subject.height == 1650.0
    assert load_config().subject.height is None  # 0: unknown
    for bad in ("1000", "2500", "'tall'"):
        with pytest.raises(ConfigError, match="subject.height_mm"):
            load_config(overrides=[parse_override(f"subject.height_mm={bad}")])


def test_a_hull_taller_than_a_person_does_not_size_the_body():
    found = auto_start(None, RIG, _silhouettes(2400.0), 4, np.random.default_rng(0), QUICK)
    # Measured: the hull of a 2400 mm body is 2440 mm tall.
    assert found.stature_source == "default" and found.shape.allclose(BodyShape())
    assert found.stature == pytest.approx(rest_height(BodyShape()))
    (warning,) = found.warnings
    assert "the visual hull is 2440 mm tall, outside the 1200-2100 mm" in warning
    assert f"the default body ({rest_height(BodyShape()):.0f} mm tall) is used" in warning


def test_a_hull_shorter_than_a_person_gives_way_to_the_given_height():
    silhouettes = _silhouettes(1000.0)
    found = auto_start(None, RIG, silhouettes, 4, np.random.default_rng(0), QUICK, height_mm=1650)
    assert found.stature_source == "height" and found.shape.allclose(default_shape(1650.0))
    (warning,) = found.warnings
    assert "the visual hull is 1000 mm tall" in warning and "given height, 1650 mm" in warning


def test_a_hull_a_person_can_have_gives_no_warning(person):
    found = auto_start(None, RIG, person, 4, np.random.default_rng(0), QUICK, height_mm=1650)
    assert found.warnings == ()


def test_the_default_rest_height_constant_is_the_kinematics():
    from humantrack.body.shape import _DEFAULT_REST_HEIGHT

    assert rest_height(BodyShape()) == pytest.approx(_DEFAULT_REST_HEIGHT, abs=1e-3)


@pytest.mark.parametrize("stature", [1250.0, 1613.0, 2050.0])
def test_a_body_from_the_stature_has_winters_heights(stature):
    shape = shape_from_stature(stature)
    assert rest_height(shape) == pytest.approx(stature, rel=1e-9)
    rest = np.zeros((1, N_DOF))
    rest[0, 2] = -lowest_points(rest, shape)[0]  # standing on the floor
    joints = dict(zip(MARKER_NAMES, markers(rest, shape)[0], strict=True))
    w = WINTER_STATURE_RATIOS
    for marker, ratio in (
        ("ankle_l", "ankle_height"),
        ("knee_r", "knee_height"),
        ("hip_l", "hip_height"),
        ("shoulder_r", "shoulder_height"),
    ):
        assert joints[marker][2] == pytest.approx(w[ratio] * stature, abs=1e-6), marker
    span = joints["shoulder_l"][1] - joints["shoulder_r"][1]
    assert span == pytest.approx(w["shoulder_width"] * stature)
    arm = np.linalg.norm(joints["wrist_l"] - joints["shoulder_l"])
    assert arm == pytest.approx((w["upper_arm"] + w["forearm"]) * stature)
    assert joints["head"][2] == pytest.approx(stature)


def test_the_automatic_starts_body_is_the_one_from_the_stature():
    assert default_shape(1613.0).allclose(shape_from_stature(1613.0))


def test_a_stature_that_is_no_length_is_refused():
    for bad in (0.0, -1600.0, float("nan")):
        with pytest.raises(InputError, match="stature"):
            shape_from_stature(bad)
