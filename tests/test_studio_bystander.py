"""The studio's second person: filmed by the cameras that face the back of the room, never in
the tracked person's ground truth."""

from __future__ import annotations

import numpy as np
import pytest
from studio_helpers import clip_loader

from humantrack.camera import humaneva_like_rig
from humantrack.render.studio import BystanderConfig, StudioConfig, StudioRenderer
from humantrack.render.studio.bystander import (
    bystander_capsules,
    bystander_mocap,
    with_bystander,
)
from humantrack.render.studio.synth import cache_key


@pytest.fixture(scope="module")
def scene():
    cams = [c.scaled(4) for c in humaneva_like_rig()]
    renderer = StudioRenderer(cams, StudioConfig())
    _, caps, mats = clip_loader()("walk")
    return cams, renderer, caps[0], mats


def _views(renderer, cam, caps, mats, config):
    other, other_mats = bystander_capsules(config, 1)
    both = with_bystander(caps, mats, other[0], other_mats)
    film = renderer.render_view(cam, *both).person
    tracked = renderer.first_hit_mask(cam, both[0], len(mats), both[2])
    alone = renderer.render_view(cam, caps, mats).person
    return film, tracked, alone


def test_the_bystander_is_seen_by_the_two_cameras_facing_the_back_only(scene):
    cams, renderer, caps, mats = scene
    seen = []
    for cam in cams:
        film, tracked, alone = _views(renderer, cam, caps, mats, BystanderConfig(enabled=True))
        np.testing.assert_array_equal(tracked, alone)  # behind the tracked person: no cover
        seen.append(int(np.count_nonzero(film & ~alone)))
    assert seen[0] == 0 and seen[1] == 0
    assert seen[2] > 50 and seen[3] > 50


def test_where_the_bystander_covers_the_tracked_person_the_truth_leaves_them_out(scene):
    cams, renderer, caps, mats = scene
    cam = cams[2]  # C3
    between = 0.5 * (cam.center[:2] + caps[:, :2].mean(axis=0))
    start = bystander_mocap(BystanderConfig(enabled=True, centre_mm=(0.0, 0.0))).positions[0, 0]
    config = BystanderConfig(enabled=True, centre_mm=tuple(between - start[:2]))
    film, tracked, alone = _views(renderer, cam, caps, mats, config)
    assert np.all(tracked <= alone)
    assert 0 < np.count_nonzero(tracked) < np.count_nonzero(alone)
    assert np.count_nonzero(film & ~tracked) > np.count_nonzero(alone & ~tracked)


def test_a_disabled_bystander_leaves_the_studio_cache_key_as_it_was():
    rig = humaneva_like_rig()
    off = StudioConfig(bystander=BystanderConfig(enabled=False, clip="jog"))
    on = StudioConfig(bystander=BystanderConfig(enabled=True))
    assert cache_key("walk", StudioConfig(), 0, rig, 5) == cache_key("walk", off, 0, rig, 5)
    assert cache_key("walk", StudioConfig(), 0, rig, 5) != cache_key("walk", on, 0, rig, 5)
