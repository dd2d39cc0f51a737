"""The floor test of eq. 6's shadows (humantrack/silhouette/floor_shadow.py)."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from humantrack.camera import humaneva_like_rig
from humantrack.pipeline.runner import FramePacket
from humantrack.pipeline.stages import SilhouetteStage
from humantrack.silhouette.calibrate import floor_points
from humantrack.silhouette.chain import ViewBackground, improved_silhouette
from humantrack.silhouette.config import FloorShadowConfig, SilhouetteConfig
from humantrack.silhouette.floor_shadow import (
    FloorShadowTest,
    floor_in_rig,
    floor_lookups,
    floor_shadow_test,
    improved_silhouettes,
    inside_floor,
    refuted_shadows,
    rig_floor,
)


@pytest.fixture(scope="module")
def rig():
    return [cam.scaled(4) for cam in humaneva_like_rig()]


def _mask_of(cam, points: np.ndarray) -> np.ndarray:
    """The pixels of ``cam`` that world points (N, 3) fall on."""
    uv, depth = cam.project(points, return_depth=True)
    w, h = cam.size
    u, v = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
    ok = (depth > 0) & (u >= 0) & (v >= 0) & (u < w) & (v < h)
    mask = np.zeros((h, w), dtype=bool)
    mask[v[ok], u[ok]] = True
    return mask


def _grid(x0, x1, y0, y1, z0, z1, step=10.0) -> np.ndarray:
    xs, ys, zs = (np.arange(a, b + 1e-9, step) for a, b in ((x0, x1), (y0, y1), (z0, z1)))
    return np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)


def test_inside_floor_against_a_square_either_way_round():
    square = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0], [0.0, 1000.0]])
    pts = np.array([[500, 500], [-10, 500], [1005, 500], [500, 1200], [np.nan, 0.0]])
    for hull in (square, square[::-1]):
        assert inside_floor(pts, hull).tolist() == [True, False, False, False, False]
        assert inside_floor(pts, hull, reach_mm=20.0).tolist() == [True, True, True, False, False]
    # (..., 3) points keep their shape; a hull without area holds nothing.
    grid = np.zeros((2, 3, 3))
    grid[..., :2] = 500.0
    assert inside_floor(grid, square).shape == (2, 3) and inside_floor(grid, square).all()
    line = np.array([[0.0, 0.0], [1000.0, 0.0]])
    assert not inside_floor(pts, line, reach_mm=100.0).any()


def test_the_rigs_floor_is_the_hull_of_its_cameras(rig):
    hull = rig_floor(rig)
    centres = np.array([c.center[:2] for c in rig])
    assert len(hull) == 4 and inside_floor(np.zeros((1, 2)), hull)[0]  # the capture area
    assert inside_floor(centres, hull, reach_mm=1.0).all()
    far = floor_points(rig[0])
    testable = floor_in_rig(far, hull)
    assert np.isnan(testable).any() and np.isfinite(testable).any()
    assert np.all(np.isfinite(testable[..., 0]) <= np.isfinite(far[..., 0]))


def test_a_cast_shadow_is_kept_and_the_persons_shaded_cloth_is_taken_back(rig):
    """A patch of floor in shadow is foreground at its floor point in every view: kept. A patch
    of the person 0.5-1.0 m up, called shadow in view 0, is plain floor at its floor points in
    the other views: refuted. The other views' foreground is the person and the shadow."""
    shadow_pts = _grid(300, 700, -200, 200, 0, 0)
    person_pts = _grid(-150, 150, -150, 150, 0, 1700, step=15.0)
    cloth_pts = _grid(-150, 150, -150, 150, 500, 1000)
    fgs = [_mask_of(c, shadow_pts) | _mask_of(c, person_pts) for c in rig]
    shadows = [np.zeros_like(m) for m in fgs]
    on_floor = _mask_of(rig[0], shadow_pts)
    cloth = _mask_of(rig[0], cloth_pts) & ~on_floor
    shadows[0] = on_floor | cloth
    config = FloorShadowConfig(tolerance=0.02, edge_px=1)
    test = FloorShadowTest(rig, config)
    refuted = refuted_shadows(shadows, fgs, test.lookups, config)
    inner = cv2.erode(fgs[0].view(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert (refuted[0] & cloth).sum() >= 0.9 * (cloth & inner).sum() > 0
    assert not np.any(refuted[0] & ~inner)  # the outline's pixels stay shadow
    assert (refuted[0] & on_floor).sum() <= 0.02 * on_floor.sum()
    every = refuted_shadows(shadows, fgs, test.lookups, replace(config, edge_px=0))
    assert np.any(every[0] & cloth & ~inner)  # without the rule the outline is judged too
    assert not any(r.any() for r in refuted[1:])  # no shadow there to judge
    # Outside the rig's floor nothing is judged: a hull elsewhere refutes nothing.
    away = rig_floor(rig) + 50000.0
    floors = [floor_in_rig(floor_points(c), away) for c in rig]
    assert not refuted_shadows(shadows, fgs, floor_lookups(rig, floors), config)[0].any()


def test_the_chain_without_the_floor_test_is_each_views_chain(rig, monkeypatch):
    """improved_silhouettes without a test is improved_silhouette per view, bit for bit; the
    paper's fixed settings and rigs of two cameras get no test."""
    rng = np.random.default_rng(3)
    h, w = rig[0].height, rig[0].width
    plates = [rng.integers(60, 200, (h, w, 3), dtype=np.uint8) for _ in range(6)]
    config = SilhouetteConfig()
    bg = ViewBackground.from_plates(plates, config)
    frames = []
    for _ in rig:
        img = plates[0].copy()
        img[40:90, 60:100] = (20, 200, 30)
        img[90:100, 60:120] = (img[90:100, 60:120] * 0.6).astype(np.uint8)  # a darker strip
        frames.append(img)
    got = improved_silhouettes(frames, [bg] * len(rig), config, None)
    for img, res in zip(frames, got, strict=True):
        want = improved_silhouette(img, bg, config)
        assert np.array_equal(res.silhouette, want.silhouette)
        assert np.array_equal(res.shadow, want.shadow)
    assert floor_shadow_test(rig, config) is not None
    assert floor_shadow_test(rig, config.fixed()) is None
    assert floor_shadow_test(rig[:2], config) is None
    off = replace(config, floor=replace(config.floor, enabled=False))
    assert floor_shadow_test(rig, off) is None
    # With the test, only what it refutes leaves the shadow.
    test = floor_shadow_test(rig, config)
    with_test = improved_silhouettes(frames, [bg] * len(rig), config, test)
    for res, want in zip(with_test, got, strict=True):
        assert not np.any(res.shadow & ~want.shadow)


def test_a_faint_shadow_seen_darker_elsewhere_is_kept(rig):
    """Where the other views' eq. 5 misses a faint shadow but their frames are darker there,
    the darkening supports it; without that evidence the other views refute it."""
    shadow_pts = _grid(300, 700, -200, 200, 0, 0)
    on_floor = [_mask_of(c, shadow_pts) for c in rig]
    fgs = [on_floor[0]] + [np.zeros_like(m) for m in on_floor[1:]]
    shadows = [on_floor[0]] + [np.zeros_like(m) for m in on_floor[1:]]
    config = FloorShadowConfig(tolerance=0.0, edge_px=0)
    lookups = FloorShadowTest(rig, config).lookups
    assert refuted_shadows(shadows, fgs, lookups, config)[0].sum() >= 0.9 * on_floor[0].sum()
    darker = refuted_shadows(shadows, fgs, lookups, config, on_floor)
    assert darker[0].sum() <= 0.05 * on_floor[0].sum()


def test_the_lookups_are_the_floor_points_projected(rig):
    """floor_lookups against Camera.project of the same floor points, pixel by pixel."""
    floors = [floor_in_rig(floor_points(c), rig_floor(rig)) for c in rig]
    lookups = floor_lookups(rig, floors)
    assert lookups[0][0] is None and lookups[0][1].shape == floors[0].shape[:2]
    rng = np.random.default_rng(0)
    h, w = floors[0].shape[:2]
    rows, cols = rng.integers(0, h, 300), rng.integers(0, w, 300)
    for j in (1, 2, 3):
        cam = rig[j]
        for r, c in zip(rows, cols, strict=True):
            point = floors[0][r, c]
            got = lookups[0][j][r, c]
            if not np.isfinite(point[0]):
                assert got == -1
                continue
            uv, depth = cam.project(point[None], return_depth=True)
            u, v = int(np.round(uv[0, 0])), int(np.round(uv[0, 1]))
            inside = depth[0] > 0 and 0 <= u < cam.width and 0 <= v < cam.height
            assert got == (v * cam.width + u if inside else -1)


def test_the_silhouette_stage_reports_what_the_floor_test_took_back(rig):
    """With calibrated cameras the stage's masks carry ``floor_refuted`` and its count goes to
    the scalars (for the recording); without them neither appears and the chain is as before."""
    rng = np.random.default_rng(5)
    h, w = rig[0].height, rig[0].width
    config = SilhouetteConfig()
    plates = [rng.integers(60, 200, (h, w, 3), dtype=np.uint8) for _ in range(6)]
    bg = ViewBackground.from_plates(plates, config)
    names = [c.name for c in rig]
    images = {}
    for name in names:
        img = plates[0].copy()
        img[40:90, 60:100] = (img[40:90, 60:100] * 0.6).astype(np.uint8)  # darker: eq. 6 shadow
        images[name] = img
    with_test = SilhouetteStage({n: bg for n in names}, config, names, None, ("improved",), rig)
    packet = FramePacket(index=0, images=images)
    with_test.process(packet)
    for name in names:
        masks = packet.data["silhouettes"][name]
        count = packet.data["scalars"][f"floor_refuted/{name}"]
        assert count == masks["floor_refuted"].sum()
        assert not np.any(masks["floor_refuted"] & masks["shadow"])
    plain = SilhouetteStage({n: bg for n in names}, config, names, None, ("improved",))
    other = FramePacket(index=0, images=images)
    plain.process(other)
    assert "floor_refuted" not in other.data["silhouettes"][names[0]]
    assert not any(k.startswith("floor_refuted") for k in other.data["scalars"])
    want = improved_silhouette(images[names[0]], bg, config).silhouette
    assert np.array_equal(other.data["silhouettes"][names[0]]["improved"], want)
