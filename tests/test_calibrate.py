"""Silhouette parameters estimated from the sequence: synthetic cases with known answers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from humantrack.camera.rig import look_at
from humantrack.errors import InputError
from humantrack.silhouette.background import fit_background, log_threshold
from humantrack.silhouette.calibrate import (
    REFERENCE_HEIGHT_PX,
    ShadowSamples,
    ViewCalibration,
    calibrate_views,
    estimate_levelset,
    estimate_shadow_config,
    floor_consistent,
    floor_points,
    hsv_changes,
)
from humantrack.silhouette.chain import ViewBackground, improved_silhouette
from humantrack.silhouette.config import LevelSetConfig, ShadowConfig, SilhouetteConfig
from humantrack.silhouette.delta import DELTA_GRID, delta_removing
from humantrack.silhouette.shadow import hsv_of, shadow_mask_hsv

SIZE = (160, 120)
# Two cameras looking down at the floor from opposite sides, and a third from above.
CAMERAS = [
    look_at("A", (2500.0, 0.0, 2500.0), (0.0, 0.0, 0.0), size=SIZE, focal=150.0),
    look_at("B", (-2500.0, 300.0, 2500.0), (0.0, 0.0, 0.0), size=SIZE, focal=150.0),
    look_at("C", (0.0, -2600.0, 2600.0), (0.0, 0.0, 0.0), size=SIZE, focal=150.0),
]
SHADOW_CENTRE, SHADOW_RADIUS = np.array([200.0, -100.0]), 500.0
SHADOW_FACTOR = 0.6


def _floor_colour(xy: np.ndarray) -> np.ndarray:
    """A smooth, coloured floor pattern, so every view sees the same floor point alike."""
    x, y = xy[..., 0], xy[..., 1]
    r = 150 + 40 * np.sin(x / 400.0)
    g = 120 + 30 * np.cos(y / 350.0)
    b = 90 + 20 * np.sin((x + y) / 500.0)
    return np.stack([r, g, b], axis=-1)


def _views(rng: np.random.Generator, noise: float = 1.0):
    """Per camera: 8 noisy plates and one frame with a cast shadow of known factor on the floor
    and, in camera A only, a blue 'person' patch (not on the floor for the other views)."""
    plates, frames, person = {}, {}, {}
    for cam in CAMERAS:
        pts = floor_points(cam)
        clean = _floor_colour(pts[..., :2])
        plates[cam.name] = [
            np.clip(clean + rng.normal(0, noise, clean.shape), 0, 255).round().astype(np.uint8)
            for _ in range(8)
        ]
        inside = np.linalg.norm(pts[..., :2] - SHADOW_CENTRE, axis=-1) < SHADOW_RADIUS
        img = np.where(inside[..., None], clean * SHADOW_FACTOR, clean)
        mask = np.zeros(inside.shape, dtype=bool)
        if cam.name == "A":
            mask[20:70, 60:90] = True
            img[mask] = (40.0, 60.0, 200.0)
        frames[cam.name] = np.clip(img + rng.normal(0, noise, img.shape), 0, 255).round()
        frames[cam.name] = frames[cam.name].astype(np.uint8)
        person[cam.name] = mask
    return plates, frames, person


def test_floor_points_lie_on_the_floor_and_project_back():
    cam = CAMERAS[0]
    pts = floor_points(cam)
    assert pts.shape == (SIZE[1], SIZE[0], 3)
    ok = np.isfinite(pts[..., 0])
    assert ok.mean() > 0.9  # the camera looks down at the floor
    np.testing.assert_allclose(pts[ok][:, 2], 0.0, atol=1e-6)
    uv = cam.project(pts[ok])
    rows, cols = np.nonzero(ok)
    np.testing.assert_allclose(uv, np.stack([cols, rows], axis=1), atol=1e-6)


def test_a_camera_looking_up_never_meets_the_floor():
    cam = look_at("U", (0.0, 0.0, 1000.0), (0.0, 500.0, 3000.0), size=(32, 24), focal=20.0)
    assert not np.isfinite(floor_points(cam)[..., 0]).any()


def test_floor_consistency_keeps_the_shadow_and_drops_the_person():
    rng = np.random.default_rng(0)
    plates, frames, person = _views(rng)
    config = SilhouetteConfig()
    bgs = {c.name: ViewBackground.from_plates(plates[c.name], config) for c in CAMERAS}
    masks, images, means = [], [], []
    for cam in CAMERAS:
        fg = np.abs(frames[cam.name].astype(float) - bgs[cam.name].mean_rgb).max(axis=2) > 8
        masks.append(fg)
        images.append(frames[cam.name])
        means.append(bgs[cam.name].mean_rgb)
    hit = floor_consistent(0, CAMERAS, images, means, masks, floor_points(CAMERAS[0]), 0.1)
    pts = floor_points(CAMERAS[0])
    shadow = np.linalg.norm(pts[..., :2] - SHADOW_CENTRE, axis=-1) < SHADOW_RADIUS - 60.0
    shadow &= ~person["A"]
    assert not (hit & person["A"]).any()
    assert hit[shadow].mean() > 0.9
    assert hit.sum() > 500


def test_calibrated_shadow_test_finds_a_shadow_of_known_v_ratio():
    rng = np.random.default_rng(1)
    plates, frames, person = _views(rng)
    config = SilhouetteConfig()
    models = {c.name: fit_background(plates[c.name], config.background) for c in CAMERAS}
    bgs = {n: ViewBackground.from_model(m) for n, m in models.items()}
    found = calibrate_views(
        CAMERAS, [frames], models, {n: b.mean_rgb for n, b in bgs.items()}, config
    )
    cal = found["A"]
    assert cal.source == "camera" and cal.samples > 500
    # The V ratio of a darkening by 0.6 is 0.6 (V = max(R, G, B)), give or take noise.
    assert cal.shadow.omega < SHADOW_FACTOR < cal.shadow.epsilon
    assert cal.shadow.omega > 0.45 and cal.shadow.epsilon < 0.7
    assert cal.shadow.tau_s < 15.0  # a grey darkening barely changes saturation
    pts = floor_points(CAMERAS[0])
    shadow = np.linalg.norm(pts[..., :2] - SHADOW_CENTRE, axis=-1) < SHADOW_RADIUS - 5.0
    shadow &= ~person["A"]
    hsv = hsv_of(frames["A"])
    everything = np.ones(shadow.shape, dtype=bool)
    called = shadow_mask_hsv(hsv, bgs["A"].mean_hsv, everything, cal.shadow)
    assert called[shadow].mean() > 0.97
    assert not called[person["A"]].any()
    # The baseline's delta removes at least 90% of the shadow pixels.
    assert cal.log10_delta_baseline in DELTA_GRID
    # The improved chain picks the estimates up from the background.
    res = improved_silhouette(frames["A"], replace(bgs["A"], calibration=cal), config)
    assert res.shadow[shadow & res.foreground].mean() > 0.97


def test_too_few_samples_fall_back_to_the_fixed_values():
    rng = np.random.default_rng(2)
    plates, _, _ = _views(rng)
    config = SilhouetteConfig()
    models = {c.name: fit_background(plates[c.name], config.background) for c in CAMERAS}
    means = {n: ViewBackground.from_model(m).mean_rgb for n, m in models.items()}
    empty = {c.name: plates[c.name][0] for c in CAMERAS}  # nothing moves
    found = calibrate_views(CAMERAS, [empty], models, means, config)
    assert {c.source for c in found.values()} == {"fixed"}
    assert found["A"].shadow == config.shadow
    assert found["B"].log10_delta_baseline == config.background.log10_delta_baseline[1]


def test_estimate_shadow_config_known_answer():
    rng = np.random.default_rng(3)
    n = 200_000
    ratio = rng.normal(0.7, 0.02, n)
    ds = rng.normal(-3.0, 2.0, n)
    dh = np.abs(rng.normal(0.0, 4.0, n))
    got = estimate_shadow_config(ShadowSamples(ratio, ds, dh, np.zeros(n)), ShadowConfig())
    assert got.omega == pytest.approx(0.7 - 4 * 0.02, abs=0.003)
    assert got.epsilon == pytest.approx(0.7 + 2.326 * 0.02 + 0.01, abs=0.003)
    assert got.tau_s == pytest.approx(-3.0 + 2.326 * 2.0 + 5.0, abs=0.1)
    assert got.tau_h == pytest.approx(2.576 * 4.0 + 5.0, abs=0.2)  # half-normal q99


def test_estimate_shadow_config_clips_and_rejects_empty():
    ratio = np.array([0.99, 0.995, 1.0, np.nan])
    big = np.full(4, 170.0)
    got = estimate_shadow_config(ShadowSamples(ratio, big, big, big), ShadowConfig())
    assert got.epsilon == 0.98 and got.omega <= got.epsilon and got.tau_h == 90.0
    with pytest.raises(InputError, match="shadow sample"):
        nan = np.array([np.nan])
        estimate_shadow_config(ShadowSamples(nan, nan, nan, nan), ShadowConfig())


def test_hsv_changes_wraps_hue():
    hi = np.array([[[178, 100, 60]]], dtype=np.uint8)
    hb = np.array([[[2, 90, 120]]], dtype=np.uint8)
    r, ds, dh = hsv_changes(hi, hb, np.ones((1, 1), dtype=bool))
    assert r[0] == 0.5 and ds[0] == 10.0 and dh[0] == 4.0


def test_estimate_levelset_scales_with_height():
    cfg = LevelSetConfig()
    assert estimate_levelset(REFERENCE_HEIGHT_PX, cfg) == (cfg.radius, cfg.margin)
    assert estimate_levelset(2 * REFERENCE_HEIGHT_PX, cfg) == (2 * cfg.radius, 2 * cfg.margin)
    assert estimate_levelset(10.0, cfg) == (3, 4)
    assert estimate_levelset(float("nan"), cfg) == (cfg.radius, cfg.margin)


def test_delta_removing_known_answer():
    # 90% of the pixels sit just above the threshold of log10 delta 50, the rest far below.
    logp = np.full(100, log_threshold(50.0) + 1e-6)
    logp[:10] = log_threshold(20000.0) - 1.0
    assert delta_removing(logp) == 50.0
    assert delta_removing(np.zeros(0)) == DELTA_GRID[-1]
    assert delta_removing(np.zeros(5)) == 0.0  # likely pixels need no delta


def test_fixed_calibration_leaves_the_config():
    cal = ViewCalibration(ShadowConfig(0.6, 0.9, 5.0, 10.0), 4, 6, 100.0, 1000, "camera", 80.0)
    config = SilhouetteConfig()
    got = cal.apply(config)
    assert got.shadow == cal.shadow and got.levelset.radius == 4 and got.levelset.margin == 6
    assert cal.apply(config.fixed()) == config.fixed()
