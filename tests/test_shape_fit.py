"""The radius fit at a known pose, and Sigma estimated from motion capture."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body.layout import DOFS, N_DOF, PART_NAMES
from humantrack.camera import humaneva_like_rig
from humantrack.render.rasterize import render_masks
from humantrack.tracking.body_model import SIGMA_DEFAULTS, default_sigma, sigma_from_states
from humantrack.tracking.shape_fit import FACTOR_LIMITS, RADIUS_GROUPS, fit_radii


def test_fit_recovers_radii_the_silhouettes_were_drawn_with(retargeted):
    clip = retargeted["walk"]
    cams = humaneva_like_rig()
    state = clip.states[10]
    true_factor = {"torso": 1.25, "thighs": 1.2, "upper_arms": 1.3, "pelvis": 1.15}
    radii = clip.shape.radii.copy()
    for group, f in true_factor.items():
        for part in RADIUS_GROUPS[group]:
            radii[PART_NAMES.index(part)] *= f
    drawn = clip.shape.replace(radii=radii)
    masks = [render_masks(state, drawn, c, 1)[0] for c in cams]
    fit = fit_radii(state, clip.shape, cams, [masks], scale=2)
    assert fit.cost_after < 0.5 * fit.cost_before
    for group, f in true_factor.items():
        assert fit.factors[group] == pytest.approx(f, abs=0.12), (group, fit.factors)
    # The lengths are left alone.
    assert fit.shape.thigh_length == clip.shape.thigh_length


def test_fit_stays_within_the_factor_limits_on_silhouettes_far_too_wide(retargeted):
    """Silhouettes drawn 3x as wide as the body: unlimited, the torso's factor passes 2; with
    the default limits every factor ends at 1.5 or less."""
    clip = retargeted["walk"]
    cams = humaneva_like_rig()
    state = clip.states[10]
    drawn = clip.shape.replace(radii=clip.shape.radii * 3.0)
    masks = [render_masks(state, drawn, c, 1)[0] for c in cams]
    loose = fit_radii(state, clip.shape, cams, [masks], scale=4, limits=(0.1, 10.0))
    assert loose.factors["torso"] > 2.0
    fit = fit_radii(state, clip.shape, cams, [masks], scale=4)
    assert FACTOR_LIMITS == (0.75, 1.5)
    assert max(fit.factors.values()) <= 1.5 + 1e-9 and min(fit.factors.values()) >= 0.75


def test_fit_checks_its_inputs(retargeted):
    clip = retargeted["walk"]
    cams = humaneva_like_rig()
    masks = [np.zeros(c.size[::-1], bool) for c in cams]
    with pytest.raises(ValueError, match="one frame of masks per state"):
        fit_radii(clip.states[:2], clip.shape, cams, [masks])
    with pytest.raises(ValueError, match="odd steps"):
        fit_radii(clip.states[0], clip.shape, cams, [masks], steps=4)


def test_sigma_from_states_is_the_rms_step_with_isotropic_travel():
    t = np.arange(50, dtype=float)
    states = np.zeros((50, N_DOF))
    states[:, 0] = 30.0 * t  # steady travel along x: std of the step is 0, RMS is 30
    states[:, 7] = 0.1 * (-1.0) ** t  # alternating joint angle: steps of 0.2
    sigma = sigma_from_states(states, gain=2.0, floor=0.01)
    assert sigma[0] == pytest.approx(60.0) and sigma[1] == pytest.approx(60.0)
    assert sigma[7] == pytest.approx(0.4)
    assert sigma[2] == 0.01  # floor
    pooled = sigma_from_states([states, np.zeros((10, N_DOF))])
    assert pooled[0] < sigma[0]


def test_default_sigma_names_every_dof_and_is_near_the_bundled_subjects_motion(retargeted):
    sigma = default_sigma()
    assert sigma.shape == (N_DOF,) and np.all(sigma > 0)
    assert len(SIGMA_DEFAULTS) == 22
    measured = sigma_from_states([c.states for c in retargeted.values()])
    names = [d.name for d in DOFS]
    sided = {}  # the defaults share one value between the left and right DOF
    for i, name in enumerate(names):
        sided.setdefault(name.replace("_l_", "_").replace("_r_", "_"), []).append(i)
    for idx in sided.values():
        measured[idx] = measured[idx].mean()
    moving = measured > 0.011  # DOFs the clips move
    np.testing.assert_allclose(sigma[moving], measured[moving], rtol=0.12)  # rounded
