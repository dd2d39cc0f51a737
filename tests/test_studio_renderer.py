"""Synthetic capture studio, the renderer: sensor exposure (mosaic kernel, colour response),
light samples and hard shadows, the config file, the per-calibration cache, and the ground
truth of full-resolution renders of every clip (joints in the mask, person in view, shadows).

Measured values behind the bounds are quoted beside them (default settings, this checkout).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from studio_helpers import clip_loader, truth_markers

from humantrack.body.layout import MARKER_NAMES
from humantrack.camera import humaneva_like_rig
from humantrack.datasets import CMU_CLIPS
from humantrack.errors import InputError
from humantrack.render.studio import (
    LightConfig,
    PersonConfig,
    RoomConfig,
    SensorConfig,
    StudioConfig,
    StudioRenderer,
    _sensor_kernels,
)
from humantrack.render.studio import _reference as ref
from humantrack.render.studio.render import SHADOW_THRESHOLD, light_samples
from humantrack.render.studio.scene import FLOOR, WALL
from humantrack.render.studio.sensor import expose, response_lut


@pytest.fixture(scope="module")
def clip_data():
    """``get(name) -> (mocap, capsules, materials)``, placed and built exactly as synth does."""
    return clip_loader()


# ------------------------------------------------------------------------------ sensor


def test_mosaic_expose_matches_py_func_and_reference(rng):
    radiance = rng.uniform(-0.1, 1.3, (16, 24, 3))
    noise = rng.standard_normal((16, 24), dtype=np.float32)
    args = (radiance, 0.93, response_lut(2.2), 4.0, 0.15**2, noise)
    fast, slow = np.empty((16, 24), np.uint8), np.empty((16, 24), np.uint8)
    _sensor_kernels._mosaic_expose(*args, fast)
    _sensor_kernels._mosaic_expose.py_func(*args, slow)
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast, ref.mosaic_reference(*args))
    # RGGB with no noise: R = 1 saturates, B = 0 is black, G on the two other sites.
    flat = np.tile([1.0, 0.25, 0.0], (4, 4, 1))
    out = np.empty((4, 4), np.uint8)
    quiet = np.zeros((4, 4), np.float32)
    _sensor_kernels._mosaic_expose(flat, 1.0, response_lut(2.2), 0.0, 0.0, quiet, out)
    green = round(255 * 0.25 ** (1 / 2.2))
    np.testing.assert_array_equal(out[:2, :2], [[255, green], [green, 0]])


def test_expose_keeps_colours_and_follows_the_response():
    """Noise-free exposure of flat colours: demosaicing with OpenCV's Bayer code matching the
    RGGB mosaic gives back every channel at 255 x^(1/gamma), within the LUT's and rounding's
    1 level."""
    cfg = dataclasses.replace(SensorConfig(), noise_sigma=0.0, shot_noise=0.0)
    for colour in ([0.5, 0.1, 0.02], [0.1, 0.6, 0.2], [0.05, 0.2, 0.7]):
        rgb = expose(np.broadcast_to(colour, (16, 16, 3)), 1.0, cfg, np.random.default_rng(0))
        want = 255 * np.asarray(colour) ** (1 / cfg.gamma)
        assert np.abs(rgb.astype(float) - want).max() <= 1.0, colour


# ------------------------------------------------------------------------ light samples


def test_light_samples_and_hard_shadows(clip_data):
    light = LightConfig()
    pts = light_samples(light)
    assert pts.shape == (light.samples, 3)
    np.testing.assert_array_equal(pts[0], light.position_mm)
    np.testing.assert_allclose(np.linalg.norm(pts[1:] - pts[0], axis=1), light.radius_mm)
    assert len({tuple(p) for p in np.round(pts, 6)}) == light.samples
    hard = dataclasses.replace(light, radius_mm=0.0)
    np.testing.assert_array_equal(light_samples(hard), [light.position_mm])
    _, walk, mats = clip_data("walk")
    cam = humaneva_like_rig()[0].scaled(2)
    blocked = {}
    for name, lc in (("soft", light), ("hard", hard)):
        r = StudioRenderer([cam], dataclasses.replace(StudioConfig(), light=lc))
        blocked[name] = r.render_view(cam, walk[0], mats).blocked
    assert set(np.unique(blocked["hard"])) == {0.0, 1.0}
    soft = blocked["soft"]
    assert np.count_nonzero((soft > 0) & (soft < 1)) > 50  # the soft light has a penumbra


# ------------------------------------------------------------------------------ config


def test_config_round_trip_and_unknown_keys(tmp_path):
    cfg = StudioConfig(
        room=RoomConfig(half_extent_mm=(4000.0, 3500.0), objects=False),
        light=LightConfig(radius_mm=0.0, samples=1, key=(0.5, 0.5, 0.4)),
        person=PersonConfig(radius_scale=1.1),
        sensor=SensorConfig(codec="XVID", quality=70, motion_blur_samples=3),
        plates=7,
    )
    cfg.write(tmp_path / "studio.toml")
    assert StudioConfig.read(tmp_path / "studio.toml") == cfg
    assert StudioConfig.read(tmp_path / "studio.toml") != StudioConfig()
    (tmp_path / "bad.toml").write_text("[light]\nradius_mm = 10.0\ncolour = [1, 1, 1]\n")
    with pytest.raises(InputError, match="light.colour") as info:
        StudioConfig.read(tmp_path / "bad.toml")
    assert info.value.field == "light.colour" and info.value.path == tmp_path / "bad.toml"
    bad = {"lights": "[lights]\nradius_mm = 1.0\n", "room": "room = 3\n", "plates": "plates = 2.5"}
    for field, text in bad.items():
        (tmp_path / "bad.toml").write_text(text)
        with pytest.raises(InputError) as info:
            StudioConfig.read(tmp_path / "bad.toml")
        assert info.value.field == field


def test_renderer_caches_per_calibration_not_per_name(clip_data):
    """Cameras of one name at two sizes get their own rays and room (they used to share)."""
    _, walk, mats = clip_data("walk")
    big, small = humaneva_like_rig()[0].scaled(2), humaneva_like_rig()[0].scaled(4)
    r = StudioRenderer([small, big], StudioConfig())
    assert r.background(small).depth.shape == (small.height, small.width)
    assert r.background(big).depth.shape == (big.height, big.width)
    alone = StudioRenderer([big], StudioConfig()).render_view(big, walk[0], mats)
    np.testing.assert_array_equal(r.render_view(big, walk[0], mats).person, alone.person)


# --------------------------------------------- full-resolution ground truth, all clips

SAMPLE_EVERY = 15


@pytest.fixture(scope="module")
def full_rig():
    """The default studio with the full-resolution default rig (rooms traced once per camera)."""
    return StudioRenderer(humaneva_like_rig(), StudioConfig())


@pytest.fixture(scope="module", params=list(CMU_CLIPS))
def sampled_views(request, full_rig, clip_data):
    """Every 15th frame of one clip rendered by every camera of the default rig, with the
    ground-truth markers (what groundtruth/joints.csv holds)."""
    mocap, caps, mats = clip_data(request.param)
    markers = truth_markers(mocap)
    views = []
    for t in range(0, mocap.n_frames, SAMPLE_EVERY):
        for cam in full_rig.cameras:
            v = full_rig.render_view(cam, caps[t], mats)
            keep = SimpleNamespace(frame=t, cam=cam, person=v.person, shadow=v.shadow)
            keep.shadow_rgb, keep.markers = v.radiance[v.shadow], markers[t]
            views.append(keep)
    return request.param, views


def test_visible_joints_project_inside_the_person_mask(sampled_views, full_rig):
    """A joint is checked where its pixel is in the image and the room surface seen through
    that pixel (``background(cam).depth``, the ray length to the room) lies beyond the joint;
    otherwise a static object hides it. Measured: all 15 joints in view and unoccluded in every
    sampled view of all three clips."""
    clip, views = sampled_views
    checked, total, outside = 0, 0, []
    for v in views:
        depth = full_rig.background(v.cam).depth
        uv, z = v.cam.project(v.markers, return_depth=True)
        px = np.floor(uv + 0.5).astype(int)
        in_image = (z > 0) & (px >= 0).all(axis=1) & (px[:, 0] < v.cam.width)
        in_image &= px[:, 1] < v.cam.height
        total += len(v.markers)
        for j in np.flatnonzero(in_image):
            col, row = px[j]
            if np.linalg.norm(v.markers[j] - v.cam.center) >= depth[row, col]:
                continue
            checked += 1
            if not v.person[row, col]:
                outside.append((v.frame, v.cam.name, MARKER_NAMES[j]))
    assert not outside, f"{clip}: joints outside the mask (frame, camera, joint): {outside}"
    assert checked >= 0.95 * total


def test_joints_lie_inside_the_capsule_body(clip_data):
    """The claim behind the previous test, in 3-D and for every frame: each marker is inside
    some capsule. Measured: the shallowest marker is 30 mm inside the surface (the wrists, at the
    end of the forearm capsule of r = 0.019 H)."""
    for clip in CMU_CLIPS:
        mocap, caps, _ = clip_data(clip)
        markers = truth_markers(mocap)
        dist = ref.point_segment_distance(
            markers[:, :, None, :], caps[:, None, :, 0:3], caps[:, None, :, 3:6]
        )
        depth_inside = np.max(caps[:, None, :, 6] - dist, axis=2)
        assert depth_inside.min() > 10.0, clip


def test_person_is_fully_in_every_view(sampled_views):
    """The mask is non-empty in every view, and never touches the image border (the rig is
    built to keep a person on the capture area fully in view). Measured: 2531-8029 pixels."""
    clip, views = sampled_views
    for v in views:
        m = v.person
        assert m.any(), (clip, v.frame, v.cam.name)
        assert not (m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any())


def test_cast_shadow_on_floor_or_wall_darker_and_outside_the_person(sampled_views, full_rig):
    """Every view shows some shadow (measured 1168-13933 pixels), all of it on the floor or a
    wall, off the person, and darker than the empty room in every channel: at most 0.9 of it
    (measured at most 0.814; the ratio nears 1 only where the light grazes the surface)."""
    clip, views = sampled_views
    for v in views:
        bg = full_rig.background(v.cam)
        assert v.shadow.sum() >= 500, (clip, v.frame, v.cam.name)
        assert np.isin(bg.materials[v.shadow], [FLOOR, WALL]).all(), (clip, v.frame, v.cam.name)
        assert not (v.shadow & v.person).any()
        assert np.all(v.shadow_rgb <= 0.9 * bg.radiance[v.shadow])


def test_room_loses_exactly_the_light_the_person_hides(full_rig, clip_data):
    """Off the person: empty room - render = albedo * key * n.l * blocked, per pixel; the shadow
    mask is where the person hides at least half of the light."""
    _, caps, mats = clip_data("walk")
    for cam in full_rig.cameras:
        bg = full_rig.background(cam)
        v = full_rig.render_view(cam, caps[0], mats)
        np.testing.assert_array_equal(v.shadow, (v.blocked >= SHADOW_THRESHOLD) & ~v.person)
        assert SHADOW_THRESHOLD == 0.5  # "at least half of the light" (render.py docstring)
        drop = bg.albedo * full_rig.key * (bg.ndotl * v.blocked)[..., None]
        np.testing.assert_allclose(
            (bg.radiance - v.radiance)[~v.person], drop[~v.person], atol=1e-12
        )
        assert v.shadow.sum() > 500
