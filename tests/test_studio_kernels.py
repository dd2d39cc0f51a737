"""Synthetic capture studio, ray-tracing kernels: the background, person and shadow passes
and the ray helpers against their py_func and the NumPy references, on a tiny custom scene and
on the default rig; hand-made ray-capsule cases.

Measured values behind the bounds are quoted beside them (default settings, this checkout).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from studio_helpers import clip_loader

from humantrack.camera import humaneva_like_rig, look_at
from humantrack.camera.model import rodrigues_to_matrix
from humantrack.render.studio import PersonConfig, RoomConfig, StudioConfig, _render_kernels
from humantrack.render.studio import _reference as ref
from humantrack.render.studio.person import (
    CAPSULE_GROUPS,
    bounding_sphere,
    capsule_reference_vectors,
    capsule_spheres,
    group_spheres,
)
from humantrack.render.studio.render import light_samples
from humantrack.render.studio.scene import CRATE, FLOOR, PILLAR, WALL, build_scene

# Pixels allowed to differ between a kernel and its NumPy reference: a pixel ray (or a segment
# to a light sample) passing within rounding error of a surface's edge or tangent can go either
# way. Measured: 0 differing pixels in every comparison below.
TIES = 2


@pytest.fixture(scope="module")
def clip_data():
    """``get(name) -> (mocap, capsules, materials)``, placed and built exactly as synth does."""
    return clip_loader()


# ------------------------------------------------------------------ a tiny custom scene


@pytest.fixture(scope="module")
def tiny(clip_data):
    """A 64 x 48 view of the default room holding only a crate and a post standing in the cast
    shadow of the balance clip's first pose, and a second post hiding the person's feet, so that
    person, occluded person, static shadow, person shadow, penumbra and their overlaps all fill
    some pixels."""
    cfg = StudioConfig()
    scene = build_scene(cfg.room, cfg.person)
    cam = look_at("T", (600, 2900, 2300), (-900, 800, 600), size=(64, 48), focal=40.0)
    origin, dirs = camera_rays(cam)
    _, caps, mats = clip_data("balance")
    s = SimpleNamespace(origin=origin, dirs=dirs, room=scene.room, colors=scene.colors)
    s.boxes = np.array([[-1900.0, -1400.0, 1300.0, 1800.0, 0.0, 350.0]])
    s.cyls = np.array([[-700.0, 550.0, 110.0, 0.0, 700.0], [330.0, 1600.0, 60.0, 0.0, 1400.0]])
    s.box_mat, s.cyl_mat = np.array([CRATE]), np.array([PILLAR, PILLAR])
    s.tile, s.lights, s.radius = scene.tile_mm, light_samples(cfg.light), cfg.light.radius_mm
    s.key, s.ambient = np.asarray(cfg.light.key), np.asarray(cfg.light.ambient)
    s.caps, s.mats = np.ascontiguousarray(caps[0]), mats
    return s


LAYERS = ("depth", "points", "normals", "materials", "albedo", "ndotl", "visibility")


def run_background(fn, s):
    """Call ``_background_pass`` (or its py_func) on namespace ``s``; the outputs by name."""
    h, w = s.dirs.shape[:2]
    out = {
        k: np.empty((h, w, 3) if k in ("points", "normals", "albedo") else (h, w)) for k in LAYERS
    }
    out["materials"] = np.empty((h, w), dtype=np.int64)
    scene = (s.room, s.boxes, s.box_mat, s.cyls, s.cyl_mat, s.colors, s.tile, s.lights)
    fn(s.origin, s.dirs, *scene, *(out[k] for k in LAYERS))
    return out


def bounds(caps):
    return CAPSULE_GROUPS, group_spheres(caps), bounding_sphere(caps)


def run_person(fn, s, depth, caps, mats, colors, key, ambient):
    """Call ``_person_pass`` (or its py_func): (rgb, bool mask)."""
    rgb, mask = np.zeros(depth.shape + (3,)), np.zeros(depth.shape, dtype=np.uint8)
    person = (caps, mats, capsule_reference_vectors(caps), *bounds(caps))
    fn(s.origin, s.dirs, depth, *person, colors, s.lights[0], key, ambient, rgb, mask)
    return rgb, mask.astype(bool)


def run_shadow(fn, s, bg, caps, rgb, mask):
    """Call ``_shadow_pass`` (or its py_func) on a copy of ``rgb``: (rgb, blocked)."""
    rgb, blocked = rgb.copy(), np.zeros(mask.shape)
    room = [bg[k] for k in ("points", "albedo", "ndotl", "visibility")]
    person = (mask.astype(np.uint8), caps, capsule_spheres(caps), *bounds(caps))
    light = (s.lights, float(s.radius), s.boxes, s.cyls, s.key, s.ambient)
    fn(*room, *person, *light, rgb, blocked)
    return rgb, blocked


def camera_rays(cam):
    rows, cols = np.mgrid[0 : cam.height, 0 : cam.width].astype(np.float64)
    origins, dirs = cam.backproject(np.stack([cols, rows], axis=-1))
    return np.ascontiguousarray(origins[0, 0]), np.ascontiguousarray(dirs)


def rig_view(cam, s):
    """``s`` (the ``tiny`` namespace) with the rays of ``cam`` and the whole default room."""
    sc = build_scene(RoomConfig(), PersonConfig())
    v = SimpleNamespace(**vars(s))
    v.origin, v.dirs = camera_rays(cam)
    v.room, v.boxes, v.box_mat = sc.room, sc.boxes, sc.box_materials
    v.cyls, v.cyl_mat = sc.cylinders, sc.cylinder_materials
    return v


def close(a, b):
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------- kernels vs py_func


def test_background_pass_matches_py_func(tiny):
    fast = run_background(_render_kernels._background_pass, tiny)
    slow = run_background(_render_kernels._background_pass.py_func, tiny)
    np.testing.assert_array_equal(fast["materials"], slow["materials"])
    for k in fast:
        close(fast[k], slow[k])
    # The view holds what the kernel distinguishes: floor, wall, both objects, and floor that
    # the objects hide from part of the light and from all of it (measured 23 and 137 pixels).
    assert set(np.unique(fast["materials"])) >= {FLOOR, WALL, CRATE, PILLAR}
    vis = fast["visibility"]
    assert np.count_nonzero((vis > 0) & (vis < 1)) >= 10 and np.count_nonzero(vis == 0) >= 30


def test_person_and_shadow_passes_match_py_func(tiny):
    bg = run_background(_render_kernels._background_pass, tiny)
    args = (tiny, bg["depth"], tiny.caps, tiny.mats, tiny.colors, tiny.key, tiny.ambient)
    rgb, mask = run_person(_render_kernels._person_pass, *args)
    rgb_slow, mask_slow = run_person(_render_kernels._person_pass.py_func, *args)
    np.testing.assert_array_equal(mask, mask_slow)
    close(rgb[mask], rgb_slow[mask])
    out, blocked = run_shadow(_render_kernels._shadow_pass, tiny, bg, tiny.caps, rgb, mask)
    out_slow, blocked_slow = run_shadow(
        _render_kernels._shadow_pass.py_func, tiny, bg, tiny.caps, rgb, mask
    )
    close(blocked, blocked_slow)
    close(out, out_slow)
    # Every branch of the shadow kernel runs (pixel counts measured: 82 person, 63 shadow,
    # 42 penumbra, 16 where the objects and the person both hide part of the light).
    assert mask.sum() >= 50
    assert np.count_nonzero(blocked >= 0.5) >= 30
    assert np.count_nonzero((blocked > 0) & (blocked < 0.5)) >= 20
    assert np.count_nonzero((blocked > 0) & (bg["visibility"] < 1)) >= 5


def _helper_cases(rng, caps):
    room = np.array([-4200.0, 4200.0, -3800.0, 3800.0, 0.0, 3200.0])
    box = np.array([-500.0, 300.0, -200.0, 400.0, 0.0, 900.0])
    cyl = np.array([100.0, -300.0, 250.0, 0.0, 1500.0])
    cap = np.array([-100.0, 50.0, 400.0, 200.0, -80.0, 1100.0, 60.0])
    light = np.array([1800.0, -1400.0, 3000.0])

    mats = [0, 1, 2, 3, 4, 5, 6, 10, 11, 12, 15]  # every texture branch

    def point():
        return rng.uniform([-3000, -3000, 50], [3000, 3000, 3000])

    def tile():
        return float(rng.choice([600.0, 1.0]))

    def towards(o, near):  # half of the rays aim at the object
        v = near + rng.normal(0, 300, 3) - o if rng.random() < 0.5 else rng.normal(size=3)
        return v / np.linalg.norm(v)

    cases = []
    for _ in range(150):
        o = point()
        cases += [
            ("_hash3", tuple(int(v) for v in rng.integers(-5000, 5000, 3))),
            ("_value_noise", (*rng.uniform(-300, 300, 2), int(rng.integers(0, 11)))),
            ("_texture", (int(rng.choice(mats)), *rng.uniform(-4000, 4000, 3), tile())),
            ("_ray_room", (o, towards(o, o), room)),
            ("_ray_box", (o, towards(o, np.array([-100.0, 100.0, 450.0])), box)),
            ("_ray_cylinder", (o, towards(o, np.array([100.0, -300.0, 750.0])), cyl)),
            ("_ray_capsule", (o, towards(o, np.array([50.0, -15.0, 750.0])), cap)),
            (
                "_segment_near_sphere",
                (o, light, np.array([*rng.uniform(-2000, 2000, 3), 300.0]), 120.0),
            ),
            ("_blocked_static", (o, light, box[None], cyl[None])),
            ("_blocked_person", (o, light, caps)),
        ]
    return cases


def test_ray_helpers_match_py_func(rng, tiny):
    results: dict[str, list[bool]] = {}
    for name, args in _helper_cases(rng, tiny.caps):
        fn = getattr(_render_kernels, name)
        fast, slow = fn(*args), fn.py_func(*args)
        np.testing.assert_allclose(np.asarray(fast, float), np.asarray(slow, float), rtol=1e-12)
        results.setdefault(name, []).append(np.all(np.isfinite(np.asarray(fast, float))))
    # Hits and misses both occur for the ray-object helpers.
    for name in ("_ray_box", "_ray_cylinder", "_ray_capsule"):
        assert 0 < sum(results[name]) < len(results[name]), name


# ---------------------------------------------------------------- kernels vs references


def test_background_pass_matches_reference(tiny):
    views = [tiny] + [rig_view(c.scaled(4), tiny) for c in humaneva_like_rig()]
    for s in views:
        fast = run_background(_render_kernels._background_pass, s)
        want = ref.background_reference(
            s.origin, s.dirs, s.room, s.boxes, s.box_mat, s.cyls, s.cyl_mat, s.lights
        )
        same = fast["materials"] == want["materials"]
        assert np.count_nonzero(~same) <= TIES
        vis_diff = np.abs(fast["visibility"] - want["visibility"]) > 1e-12
        assert np.count_nonzero(vis_diff) <= TIES
        for k in ("depth", "points", "normals", "ndotl"):
            np.testing.assert_allclose(fast[k][same], want[k][same], rtol=1e-9, atol=1e-9)
        # Albedo is the material's colour times one grey texture factor in [0.45, 1.25] (the
        # range of the texture functions: grout, skirting and tiles of 0.88-1.12 x 0.9-1.1).
        factor = fast["albedo"] / s.colors[fast["materials"]]
        assert np.allclose(factor, factor[..., :1]), "texture is not grey"
        assert 0.45 - 1e-9 <= factor.min() and factor.max() <= 1.25 + 1e-9


def test_person_pass_matches_reference(tiny, clip_data):
    """Mask by segment-to-axis distance; the capsule hit first and its surface normal by
    bisection. Each capsule gets its own colour (red 1, green (k + 1) / 32, blue 1) and a material
    id without a pattern (texture 0.95-1.05), key 1 and ambient 0.5, so that green / red names the
    capsule and red / (0.5 + n.l) is the texture factor."""
    _, walk, _ = clip_data("walk")
    views = [(tiny, tiny.caps)] + [
        (rig_view(c.scaled(4), tiny), walk[t]) for c in humaneva_like_rig() for t in (0, 160)
    ]
    for s, caps in views:
        caps = np.ascontiguousarray(caps)
        depth = run_background(_render_kernels._background_pass, s)["depth"]
        n = len(caps)
        colors = np.ones((20 + n, 3))
        colors[20:, 1] = (np.arange(n) + 1) / 32
        mats = 20 + np.arange(n)
        rgb, mask = run_person(
            _render_kernels._person_pass, s, depth, caps, mats, colors, np.ones(3), np.full(3, 0.5)
        )
        want = ref.person_mask_reference(s.origin, s.dirs, depth, caps)
        assert np.count_nonzero(mask != want) <= TIES
        assert mask.sum() >= 50
        if s is tiny:  # the post hides some of the person (measured 10 pixels)
            unhidden = ref.person_mask_reference(s.origin, s.dirs, np.full(depth.shape, 1e5), caps)
            assert np.count_nonzero(unhidden & ~mask) >= 5
        t, index, normal = ref.first_hit_reference(s.origin, s.dirs, depth, caps)
        np.testing.assert_array_equal(index >= 0, want)
        both = mask & (index >= 0)
        hit = np.rint(rgb[..., 1] / np.where(mask, rgb[..., 0], 1.0) * 32).astype(int) - 1
        assert np.count_nonzero(hit[both] != index[both]) <= TIES
        x = s.origin + t[both][:, None] * s.dirs[both]
        to_light = s.lights[0] - x
        ndotl = np.maximum(
            np.sum(normal[both] * to_light, -1) / np.linalg.norm(to_light, axis=-1), 0
        )
        tex = rgb[both][:, 0] / (0.5 + ndotl)
        assert tex.min() >= 0.95 - 1e-6 and tex.max() <= 1.05 + 1e-6


def test_shadow_pass_matches_reference(tiny, clip_data):
    _, walk, mats = clip_data("walk")
    views = [(tiny, tiny.caps), (rig_view(humaneva_like_rig()[2].scaled(4), tiny), walk[80])]
    for s, caps in views:
        caps = np.ascontiguousarray(caps)
        bg = run_background(_render_kernels._background_pass, s)
        rgb, mask = run_person(
            _render_kernels._person_pass, s, bg["depth"], caps, mats, s.colors, s.key, s.ambient
        )
        out, blocked = run_shadow(_render_kernels._shadow_pass, s, bg, caps, rgb, mask)
        want, vis = ref.shadow_reference(
            bg["points"], bg["ndotl"], bg["visibility"], mask, caps, s.lights, s.boxes, s.cyls
        )
        differ = np.abs(blocked - want) > 1e-12
        assert np.count_nonzero(differ) <= TIES
        assert np.count_nonzero(want >= 0.5) >= 20 and np.count_nonzero((want > 0) & (want < 0.5))
        room = ~mask & ~differ
        lit = bg["albedo"] * (s.ambient + s.key * (bg["ndotl"] * vis)[..., None])
        np.testing.assert_allclose(out[room], lit[room], rtol=1e-12, atol=1e-12)


ROOT3 = np.sqrt(3.0)


@pytest.mark.parametrize(
    ("origin", "direction", "expected"),
    [
        # Capsule (0, 0, -100)-(0, 0, 100), r = 20. Expected t from the geometry:
        ((-200, 0, 0), (1, 0, 0), 180.0),  # through the middle: the cylinder at x = -20
        ((-200, 0, -50), (1, 0, ROOT3 / 3), 180.0 * 2 / ROOT3),  # 30 deg up: z = 54 at the hit
        ((-200, 0, 110), (1, 0, 0), 200.0 - np.sqrt(20**2 - 10**2)),  # end sphere, 10 above b
        ((5, 0, -300), (0, 0, 1), 200.0 - np.sqrt(20**2 - 5**2)),  # parallel: end sphere a
        ((5, 0, 300), (0, 0, -1), 200.0 - np.sqrt(20**2 - 5**2)),  # parallel: end sphere b
        ((-200, 0, 0), (0, 1, 0), np.inf),  # misses beside
        ((-200, 0, 125), (1, 0, 0), np.inf),  # passes over the end sphere
        ((25, 0, -300), (0, 0, 1), np.inf),  # parallel outside the radius
        ((-200, 0, 0), (-1, 0, 0), np.inf),  # capsule behind the ray
    ],
)
def test_ray_capsule_hand_made_cases(origin, direction, expected, rng):
    """Each case also under random rigid motions (t does not change), and a nearly parallel ray
    against the end sphere's quadratic."""
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    d /= np.linalg.norm(d)
    cap = np.array([0.0, 0.0, -100.0, 0.0, 0.0, 100.0, 20.0])
    for k in range(4):
        R = np.eye(3) if k == 0 else rodrigues_to_matrix(rng.normal(size=3))
        shift = np.zeros(3) if k == 0 else rng.uniform(-1000, 1000, 3)
        moved = np.concatenate([R @ cap[:3] + shift, R @ cap[3:6] + shift, cap[6:]])
        for fn in (_render_kernels._ray_capsule, _render_kernels._ray_capsule.py_func):
            t = fn(R @ o + shift, R @ d, moved)
            np.testing.assert_allclose(t, expected, rtol=1e-9)
    tilt = np.array([np.sin(1e-6), 0.0, np.cos(1e-6)])
    start = np.array([5.0, 0.0, -300.0])
    oc = start - cap[:3]
    b = tilt @ oc
    want = -b - np.sqrt(b * b - (oc @ oc - 20.0**2))
    np.testing.assert_allclose(_render_kernels._ray_capsule(start, tilt, cap), want, rtol=1e-9)
