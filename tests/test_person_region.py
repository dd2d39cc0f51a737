"""The tracked person's region: other people far from the body are cut, the body is kept, and
the region grows with the motion."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body.layout import N_DOF, dof_index
from humantrack.body.shape import BodyShape
from humantrack.camera import humaneva_like_rig
from humantrack.config import TrackConfig
from humantrack.errors import ConfigError, InputError
from humantrack.render.rasterize import render_masks
from humantrack.settings import build
from humantrack.silhouette.person_region import (
    PersonRegionConfig,
    limit_to_region,
    person_regions,
    region_margin_mm,
)


def _standing() -> np.ndarray:
    x = np.zeros(N_DOF)
    x[dof_index("root_tz")] = 950.0
    for side in ("l", "r"):
        x[dof_index(f"shoulder_{side}_abduction")] = np.deg2rad(30)
    return x


def test_a_second_person_far_from_the_body_is_cut_and_the_body_kept():
    shape, cams = BodyShape(), humaneva_like_rig()
    x = _standing()
    other = x.copy()
    other[dof_index("root_tx")] += 1800.0  # a second person 1.8 m away
    regions = person_regions(x, None, shape, cams, PersonRegionConfig())
    kept_second, all_second = 0, 0
    for k, cam in enumerate(cams):
        body = render_masks(x, shape, cam)[0]
        second = render_masks(other, shape, cam)[0] & ~body
        kept = limit_to_region(body | second, regions[k])
        assert regions[k].shape == (cam.height, cam.width)
        assert np.array_equal(kept & body, body)  # nothing of the tracked body is cut
        kept_second += np.count_nonzero(kept & second)
        all_second += np.count_nonzero(second)
    # Only where the second person overlaps the tracked one's margin in the image is kept.
    assert all_second > 0 and kept_second < 0.1 * all_second


def test_the_region_grows_with_the_motion_and_keeps_a_fast_body():
    shape, cams = BodyShape(), humaneva_like_rig()
    x = _standing()
    velocity = np.zeros(N_DOF)
    velocity[dof_index("root_tx")] = 90.0  # 90 mm per frame: a fast run at 60 frames/s
    config = PersonRegionConfig(margin_mm=30.0, motion_gain=3.0)
    assert region_margin_mm(x, None, shape, config) == 30.0
    assert region_margin_mm(x, velocity, shape, config) == pytest.approx(30.0 + 3.0 * 90.0)
    ahead = x + 2.5 * velocity  # faster still than the last step predicts
    with_motion = person_regions(x, velocity, shape, cams, config)
    still = person_regions(x, None, shape, cams, PersonRegionConfig(margin_mm=30.0))
    cut_still = 0
    for k, cam in enumerate(cams):
        body = render_masks(ahead, shape, cam)[0]
        assert np.count_nonzero(body & ~with_motion[k]) == 0
        cut_still += np.count_nonzero(body & ~still[k])
    assert cut_still > 0  # without the motion term the same body would be cut


def test_the_region_settings_are_checked():
    with pytest.raises(InputError):
        PersonRegionConfig(margin_mm=-1.0)
    with pytest.raises(ConfigError, match="region.scale"):
        build(TrackConfig, {"region": {"scale": 3}})
