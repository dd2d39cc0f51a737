"""The segment-length fit over several frames, and bodies of given stature fractions."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body.kinematics import markers, rest_height
from humantrack.body.shape import WINTER_STATURE_RATIOS, shape_from_stature
from humantrack.camera import humaneva_like_rig
from humantrack.errors import InputError
from humantrack.io.retarget import fit_points
from humantrack.render.rasterize import render_masks
from humantrack.tracking.length_fit import LENGTH_GROUPS, RATIO_LIMITS, fit_lengths

STATURE = 1610.0
FRAMES = (0, 6, 12)


def test_shape_from_stature_takes_fractions_and_keeps_the_stature():
    w = WINTER_STATURE_RATIOS
    long_legs = {"hip_height": 1.06 * w["hip_height"], "knee_height": 1.06 * w["knee_height"]}
    body = shape_from_stature(STATURE, long_legs)
    winter = shape_from_stature(STATURE)
    assert shape_from_stature(STATURE, {}).allclose(winter)
    legs = body.thigh_length + body.shin_length
    assert legs == pytest.approx(winter.thigh_length + winter.shin_length + 0.06 * 0.530 * STATURE)
    # The torso takes up the longer legs; the head and the stature stay.
    assert body.torso_length < winter.torso_length
    assert body.head_length == pytest.approx(winter.head_length)
    assert rest_height(body) == pytest.approx(STATURE, abs=1.0)
    with pytest.raises(InputError, match="unknown"):
        shape_from_stature(STATURE, {"neck": 0.9})
    with pytest.raises(InputError, match="ankle < knee < hip"):
        shape_from_stature(STATURE, {"knee_height": 0.6})


def _scene(retargeted, ratios):
    """Silhouettes (at 1/4) of the walk's poses drawn with a body of ``ratios``, and those
    poses carried over to the Winter body (as a track with the Winter body would find them)."""
    cams = humaneva_like_rig()
    drawn = shape_from_stature(STATURE, ratios)
    poses = retargeted["walk"].states[list(FRAMES)]
    masks = [[render_masks(x, drawn, c, 4)[0] for c in cams] for x in poses]
    winter = shape_from_stature(STATURE)
    marks = markers(poses, drawn)
    start = np.stack(
        [fit_points(m[None], None, winter, x0=x)[0] for m, x in zip(marks, poses, strict=True)]
    )
    return cams, masks, start


def test_fit_finds_legs_longer_than_winters(retargeted):
    w = WINTER_STATURE_RATIOS
    ratios = {"hip_height": 1.06 * w["hip_height"], "knee_height": 1.06 * w["knee_height"]}
    cams, masks, start = _scene(retargeted, ratios)
    fit = fit_lengths(
        start, STATURE, cams, masks, np.random.default_rng(0), groups=["legs"], sweeps=2
    )
    assert fit.factors["hip_height"] > 1.03, fit.factors
    assert fit.factors["hip_height"] == pytest.approx(fit.factors["knee_height"])
    assert fit.cost_after < fit.cost_before  # re-annealing alone gives this: see LengthFit
    assert fit.states.shape == start.shape
    # Only the fractions of the group fitted change.
    assert fit.factors["upper_arm"] == 1.0 and fit.factors["shoulder_height"] == 1.0
    assert fit.shape.allclose(shape_from_stature(STATURE, fit.ratios))


def test_fit_keeps_winters_body_on_its_own_silhouettes(retargeted):
    cams, masks, start = _scene(retargeted, {})
    fit = fit_lengths(
        start, STATURE, cams, masks, np.random.default_rng(0), groups=["legs", "arms"], sweeps=1
    )
    assert fit.factors["hip_height"] == pytest.approx(1.0, abs=0.031), fit.factors
    assert fit.factors["upper_arm"] == pytest.approx(1.0, abs=0.031), fit.factors


def test_fit_stays_within_the_ratio_limits(retargeted):
    """Legs drawn 20 % longer than Winter's: the fit stops at the limit, 1.08."""
    w = WINTER_STATURE_RATIOS
    ratios = {"hip_height": 1.2 * w["hip_height"], "knee_height": 1.2 * w["knee_height"]}
    cams, masks, start = _scene(retargeted, ratios)
    fit = fit_lengths(
        start, STATURE, cams, masks, np.random.default_rng(0), groups=["legs"], span=0.1,
        sweeps=1,
    )  # fmt: skip
    assert RATIO_LIMITS == (0.92, 1.08)
    assert fit.factors["hip_height"] == pytest.approx(1.08)


def test_fit_checks_its_inputs(retargeted):
    cams = humaneva_like_rig()
    masks = [np.zeros(c.size[::-1], bool) for c in cams]
    states = retargeted["walk"].states[:2]
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="one frame of masks per state"):
        fit_lengths(states, STATURE, cams, [masks], rng)
    with pytest.raises(InputError, match="unknown"):
        fit_lengths(states[:1], STATURE, cams, [masks], rng, groups=["neck"])
    with pytest.raises(InputError, match="odd steps"):
        fit_lengths(states[:1], STATURE, cams, [masks], rng, steps=4)
    assert set(LENGTH_GROUPS["legs"]) <= set(WINTER_STATURE_RATIOS)
