"""Localized level set: kernels against py_func and NumPy references; recovery of a known blob.

The NumPy references follow ``localized_seg.m`` (Lankton 2008) point by point: explicit window
slices per band pixel for u, v, A_in, A_out, and whole-array central differences for kappa.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

from humantrack.errors import InputError
from humantrack.silhouette import _levelset_kernels as _k
from humantrack.silhouette import levelset
from humantrack.silhouette.config import LevelSetConfig
from humantrack.silhouette.levelset import PATIENCE, LevelSetResult, reach, refine

N = 80
ELLIPSE = (40.3, 39.6, 22.0, 15.0)  # centre x, centre y, semi-axis x, semi-axis y (pixels)
#: Enough iterations to travel 4 px at the speeds seen on the noisy blob (28-47 used).
LONG = LevelSetConfig(iterations=60, energy="mean_separation")


def ellipse_scene(noise: float = 0.05, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """80 x 80 image: an ellipse of level 0.7 on 0.3 (8 x 8 supersampled edges) plus noise.

    Returns the image and the true mask (pixel centres inside the ellipse).
    """
    cx, cy, ax, ay = ELLIPSE
    yy, xx = np.mgrid[0:N, 0:N].astype(np.float64)
    sub = (np.arange(8) + 0.5) / 8 - 0.5
    cover = np.zeros((N, N))
    for dy in sub:
        for dx in sub:
            cover += ((xx + dx - cx) / ax) ** 2 + ((yy + dy - cy) / ay) ** 2 <= 1.0
    cover /= 64.0
    rng = np.random.default_rng(seed)
    image = 0.3 + 0.4 * cover + noise * rng.standard_normal((N, N))
    truth = ((xx - cx) / ax) ** 2 + ((yy - cy) / ay) ** 2 <= 1.0
    return image, truth


def true_boundary(samples: int = 4000) -> np.ndarray:
    """Points (x, y) on the true ellipse."""
    cx, cy, ax, ay = ELLIPSE
    t = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    return np.stack([cx + ax * np.cos(t), cy + ay * np.sin(t)], axis=1)


def densify(polylines: list[np.ndarray], step: float = 0.05) -> np.ndarray:
    """Points every ``step`` px along the polylines' segments."""
    out = []
    for line in polylines:
        a, b = line[:-1], line[1:]
        n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(int), 1)
        for p, q, k in zip(a, b, n, strict=True):
            t = np.arange(k)[:, None] / k
            out.append(p + t * (q - p))
        out.append(line[-1:])
    return np.concatenate(out)


def hausdorff(result: LevelSetResult) -> tuple[float, float]:
    """(max distance result -> truth, max distance truth -> result) of the contours, px."""
    truth_pts = true_boundary()
    found = densify(result.contours)
    return (
        float(cKDTree(truth_pts).query(found)[0].max()),
        float(cKDTree(found).query(truth_pts)[0].max()),
    )


# --- NumPy references ---------------------------------------------------------------------


def reference_step(phi, image, rad, band, alpha, chan_vese, active):
    """One update as ``localized_seg.m``, with the exact curvature; returns F, kappa, new, dt."""
    h, w = phi.shape
    r0, r1, c0, c1 = active
    pad = np.pad(phi, 1, mode="edge")  # clamped neighbours
    px = (pad[1:-1, 2:] - pad[1:-1, :-2]) / 2.0
    py = (pad[2:, 1:-1] - pad[:-2, 1:-1]) / 2.0
    pxx = pad[1:-1, 2:] - 2.0 * phi + pad[1:-1, :-2]
    pyy = pad[2:, 1:-1] - 2.0 * phi + pad[:-2, 1:-1]
    pxy = (pad[2:, 2:] - pad[2:, :-2] - pad[:-2, 2:] + pad[:-2, :-2]) / 4.0
    g2 = px**2 + py**2
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(
            g2 < 1e-12, 0.0, (pxx * py**2 - 2.0 * px * py * pxy + pyy * px**2) / g2**1.5
        )
    in_active = np.zeros((h, w), dtype=bool)
    in_active[r0:r1, c0:c1] = True
    idx = np.argwhere(in_active & (np.abs(phi) <= band))
    eps = np.finfo(np.float64).eps
    force = np.zeros((h, w))
    for r, c in idx:
        img = image[max(r - rad, 0) : r + rad + 1, max(c - rad, 0) : c + rad + 1]
        sub = phi[max(r - rad, 0) : r + rad + 1, max(c - rad, 0) : c + rad + 1]
        a_in = np.count_nonzero(sub <= 0) + eps
        a_out = np.count_nonzero(sub > 0) + eps
        u = img[sub <= 0].sum() / a_in
        v = img[sub > 0].sum() / a_out
        i = image[r, c]
        if chan_vese:
            force[r, c] = -(u - v) * (2 * i - u - v)
        else:
            force[r, c] = -(u - v) * ((i - u) / a_in + (i - v) / a_out)
    sel = tuple(idx.T)
    dphi = force[sel] / np.abs(force[sel]).max() + alpha * kappa[sel]
    dt = 0.45 / (np.abs(dphi).max() + eps)
    new = phi.copy()
    new[sel] += dt * dphi
    curv = np.zeros((h, w))
    curv[sel] = kappa[sel]
    return force, curv, new, dt


def reference_redistance(phi, far, window):
    """Brute force: front distances |phi| / |g| and min over same-side front tangent lines."""
    h, w = phi.shape
    inside = phi <= 0
    out = np.where(inside, -far, far).astype(np.float64)
    front = np.zeros((h, w), dtype=bool)
    feet = []
    for r in range(h):
        for c in range(w):
            p = phi[r, c]
            g, crossed = [], False
            for lo, hi in (
                ((r, max(c - 1, 0)), (r, min(c + 1, w - 1))),
                ((max(r - 1, 0), c), (min(r + 1, h - 1), c)),
            ):
                cand = [p - phi[lo]] if inside[lo] != inside[r, c] else []
                cand += [phi[hi] - p] if inside[hi] != inside[r, c] else []
                crossed |= bool(cand)
                span = (hi[0] - lo[0]) + (hi[1] - lo[1])
                central = (phi[hi] - phi[lo]) / span if span else 0.0
                g.append(max(cand, key=abs) if cand else central)
            if not crossed:
                continue
            gx, gy = g
            norm = np.hypot(gx, gy)
            front[r, c] = True
            out[r, c] = p / norm if p > 0 else -abs(p) / norm
            feet.append((r, c, r - p * gy / norm**2, c - p * gx / norm**2, gy / norm, gx / norm))
    for r, c, fr, fc, nr, nc in feet:
        rr, cc = np.mgrid[max(r - window, 0) : r + window + 1, max(c - window, 0) : c + window + 1]
        rr, cc = rr.ravel(), cc.ravel()
        keep = (rr < h) & (cc < w)
        rr, cc = rr[keep], cc[keep]
        keep = ~front[rr, cc] & (inside[rr, cc] == inside[r, c])
        rr, cc = rr[keep], cc[keep]
        normal = (rr - fr) * nr + (cc - fc) * nc
        tangent = np.maximum(np.abs((rr - fr) * nc - (cc - fc) * nr) - 1.0, 0.0)
        d = np.hypot(normal, tangent)
        better = d < np.abs(out[rr, cc])
        out[rr[better], cc[better]] = -d[better] if inside[r, c] else d[better]
    return out


def integrals(image, phi):
    """Integral images of I H(-phi), H(-phi) and I, as the wrapper builds them."""
    inside = phi <= 0
    return (
        cv2.integral(np.where(inside, image, 0.0), sdepth=cv2.CV_64F),
        cv2.integral(inside.astype(np.uint8), sdepth=cv2.CV_64F),
        cv2.integral(image, sdepth=cv2.CV_64F),
    )


def reference_refine(feature, initial, config):
    """The whole-image computation: every kernel visits every pixel of the image (no region of
    interest, no narrow band), integral images from ``cv2.integral``, one Python iteration at
    a time. Only the initial mask's bounding box grown by the margin may move, as in refine.

    Returns the mask, phi (float32) and the iterations run.
    """
    feat = np.asarray(feature, dtype=np.float64)
    h, w = feat.shape
    x, y, bw, bh = cv2.boundingRect(initial.astype(np.uint8))
    m = config.margin
    active = np.array(
        [max(y - m, 0), min(y + bh + m, h), max(x - m, 0), min(x + bw + m, w)], dtype=np.int64
    )
    rd = _k.Redistance((h, w), reach(config.band))
    phi = np.empty((h, w))
    rd(np.where(initial, -0.5, 0.5), phi)
    sum_all = cv2.integral(feat, sdepth=cv2.CV_64F)
    force, curv, stepped = (np.empty((h, w)) for _ in range(3))
    cols = np.empty((h, w + 1), dtype=np.int32)
    lo, hi = all_columns((h, w))
    inside, still, done = initial.copy(), 0, 0
    for it in range(1, config.iterations + 1):
        sum_in = cv2.integral(np.where(inside, feat, 0.0), sdepth=cv2.CV_64F)
        count_in = cv2.integral(inside.astype(np.uint8), sdepth=cv2.CV_64F)
        _k._band_update(
            phi, feat, sum_in, count_in, sum_all, config.radius, config.band, config.alpha,
            config.energy == "chan_vese", active, lo, hi, force, curv, cols, stepped,
        )  # fmt: skip
        rd(stepped, phi)
        now = phi <= 0
        still = still + 1 if np.array_equal(now, inside) else 0
        inside, done = now, it
        if still >= PATIENCE:
            break
    return inside, phi.astype(np.float32), done


def assert_same_as_whole_image(feature, initial, config):
    """refine (box and narrow band) equals reference_refine bit for bit."""
    result = refine(feature, initial, config)
    mask, phi, done = reference_refine(feature, initial, config)
    np.testing.assert_array_equal(result.mask, mask)
    np.testing.assert_array_equal(result.phi, phi)
    assert result.iterations == done
    return result


# --- kernels ----------------------------------------------------------------------------------


def kernel_inputs(seed: int = 3, shape=(40, 46)):
    """A perturbed signed distance of a disk, a noisy feature and the integral images."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    phi = np.hypot(xx - 21.3, yy - 18.8) - 11.0 + 0.3 * np.sin(xx / 3.0)
    image = 0.3 + 0.4 * (np.hypot(xx - 23, yy - 20) < 12) + 0.05 * rng.standard_normal(shape)
    return phi, image, integrals(image, phi)


def all_columns(shape):
    """Column bounds ``lo, hi`` (h,) that make a kernel visit every pixel."""
    return np.zeros(shape[0], dtype=np.int64), np.full(shape[0], shape[1], dtype=np.int64)


def run_band_update(fn, phi, image, sums, rad, chan_vese, active, alpha=0.2):
    force, curv, out = (np.empty_like(phi) for _ in range(3))
    cols = np.empty((phi.shape[0], phi.shape[1] + 1), dtype=np.int32)
    lo, hi = all_columns(phi.shape)
    dt = fn(phi, image, *sums, rad, 1.2, alpha, chan_vese, active, lo, hi, force, curv, cols, out)
    return force, curv, out, dt


@pytest.mark.parametrize("chan_vese", [False, True])
@pytest.mark.parametrize("rad", [1, 4, 9])
def test_band_update_matches_py_func_and_numpy_reference(chan_vese, rad):
    phi, image, sums = kernel_inputs()
    active = np.array([2, 37, 0, 40], dtype=np.int64)  # touches the left border on purpose
    jit = run_band_update(_k._band_update, phi, image, sums, rad, chan_vese, active)
    py = run_band_update(_k._band_update.py_func, phi, image, sums, rad, chan_vese, active)
    ref = reference_step(phi, image, rad, 1.2, 0.2, chan_vese, tuple(active))
    for a, b, c in zip(jit, py, ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(a, c, rtol=1e-9, atol=1e-12)
    assert jit[3] > 0.0
    # max |dphi| is exactly 0.45 / dt: the fastest band pixel moves by 0.45.
    assert np.abs(jit[2] - phi).max() == pytest.approx(0.45, rel=1e-12)


def test_band_update_leaves_flat_energy_alone():
    """Constant feature and alpha = 0: F = 0 everywhere, so nothing moves (dt = 0)."""
    phi, _, _ = kernel_inputs()
    image = np.full(phi.shape, 0.5)
    sums = integrals(image, phi)
    active = np.array([0, 40, 0, 46], dtype=np.int64)
    _, _, out, dt = run_band_update(_k._band_update, phi, image, sums, 9, False, active, 0.0)
    assert dt == 0.0
    np.testing.assert_array_equal(out, phi)


def test_curvature_of_a_circle_is_one_over_radius_at_every_angle():
    """The reference code's phi_xy has the wrong sign (kappa ~ 0 at 45 degrees); ours does not."""
    yy, xx = np.mgrid[0:101, 0:101].astype(np.float64)
    phi = np.hypot(xx - 50.0, yy - 50.0) - 30.0
    for angle in np.deg2rad([0, 20, 45, 70, 135, 225, 300]):
        r = int(round(50 + 30 * np.sin(angle)))
        c = int(round(50 + 30 * np.cos(angle)))
        radius = np.hypot(r - 50.0, c - 50.0)
        assert _k._curvature(phi, r, c) == pytest.approx(1.0 / radius, rel=0.01)


def test_redistance_matches_py_func_and_brute_force():
    phi, _, _ = kernel_inputs(shape=(30, 34))
    phi = 1.7 * phi  # not a distance: the re-initialisation must fix the slope
    far = 4
    rd = _k.Redistance(phi.shape, far)
    jit = np.empty_like(phi)
    rd(phi, jit)
    py = np.empty_like(phi)
    foot = np.empty_like(rd.foot)
    front = np.empty_like(rd.is_front)
    cols = np.empty_like(rd.front_cols)
    count = np.empty_like(rd.front_count)
    _k._interface.py_func(phi, float(far), py, foot, front, cols, count, *all_columns(phi.shape))
    _k._spread.py_func(py, foot, front, cols, count, rd.window)
    np.testing.assert_allclose(jit, py, rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(front, rd.is_front)
    np.testing.assert_allclose(
        jit, reference_redistance(phi, far, rd.window), rtol=1e-12, atol=1e-12
    )
    np.testing.assert_array_equal(jit <= 0, phi <= 0)


@pytest.mark.parametrize("angle", [0.0, 17.0, 45.0, 63.0])
def test_redistance_is_exact_for_a_straight_front_and_close_for_a_circle(angle):
    yy, xx = np.mgrid[0:50, 0:50].astype(np.float64)
    t = np.deg2rad(angle)
    line = (xx - 25.3) * np.cos(t) + (yy - 24.6) * np.sin(t)
    out = np.empty_like(line)
    _k.Redistance(line.shape, reach(1.2))(3.0 * line, out)  # slope 3: must come back to 1
    core = np.abs(line) < 3.0
    core[:5] = core[-5:] = False
    core[:, :5] = core[:, -5:] = False
    np.testing.assert_allclose(out[core], line[core], atol=1e-12)
    circle = np.hypot(xx - 25.2, yy - 24.7) - 12.0
    _k.Redistance(circle.shape, reach(1.2))(circle, out)
    near = np.abs(circle) < 2.6  # what the band and its stencils read (band 1.2)
    assert np.abs(out - circle)[near].max() < 0.1  # measured 0.07 for radius 12
    assert np.all(np.abs(out[~near]) > 2.0)


def test_integrals_equal_cv2_bit_for_bit():
    rng = np.random.default_rng(5)
    feature = rng.standard_normal((37, 53)) * 100.0  # not integers: the order of sums matters
    inside = rng.random((37, 53)) < 0.4
    for fn in (_k._integrals, _k._integrals.py_func):
        count_in, sum_in = np.empty((38, 54)), np.empty((38, 54))
        fn(inside, feature, count_in, sum_in)
        np.testing.assert_array_equal(count_in, cv2.integral(inside.view(np.uint8), sdepth=6))
        np.testing.assert_array_equal(
            sum_in, cv2.integral(np.where(inside, feature, 0.0), sdepth=cv2.CV_64F)
        )


def square_dilation_bounds(mask, d):
    """Per-row [min, max + 1) columns of ``mask`` dilated by a (2d + 1) square; (w, 0) if empty."""
    grown = ndi.binary_dilation(mask, np.ones((2 * d + 1, 2 * d + 1), bool)) if d else mask
    h, w = mask.shape
    lo, hi = np.full(h, w), np.zeros(h, dtype=np.int64)
    for r in range(h):
        cols = np.flatnonzero(grown[r])
        if cols.size:
            lo[r], hi[r] = cols[0], cols[-1] + 1
    return lo, hi


def test_near_columns_hold_every_near_pixel_and_grow_is_a_square_dilation():
    phi, _, _ = kernel_inputs(shape=(30, 34))
    rd = _k.Redistance(phi.shape, reach(1.2))
    out = np.empty_like(phi)
    rd(1.7 * phi, out)
    front = rd.is_front.astype(bool)
    want = square_dilation_bounds(front, rd.window)
    for near, grow in ((_k._near_columns, _k._grow), (_k._near_columns.py_func, _k._grow.py_func)):
        lo, hi = np.empty(30, np.int64), np.empty(30, np.int64)
        near(rd.front_cols, rd.front_count, rd.window, lo, hi)
        np.testing.assert_array_equal(lo, want[0])
        np.testing.assert_array_equal(hi, want[1])
        cols = np.arange(34)
        inner = (cols >= lo[:, None]) & (cols < hi[:, None])
        assert np.all(np.abs(out[~inner]) == reach(1.2))  # outside the columns: +-far
        for d in (1, 2):
            lo_d, hi_d = np.empty(30, np.int64), np.empty(30, np.int64)
            grow(lo, hi, d, 34, lo_d, hi_d)
            ref = square_dilation_bounds(inner, d)
            np.testing.assert_array_equal(lo_d, ref[0])
            np.testing.assert_array_equal(hi_d, ref[1])


def test_update_inside_matches_py_func_and_numpy():
    phi, _, _ = kernel_inputs(shape=(20, 24))
    lo, hi = np.full(20, 3, np.int64), np.full(20, 17, np.int64)
    lo[5], hi[5] = 24, 0  # an empty row
    for fn in (_k._update_inside, _k._update_inside.py_func):
        inside = np.zeros((20, 24), dtype=bool)
        assert fn(phi, inside, lo, hi)
        want = phi <= 0
        want[:, :3] = want[:, 17:] = want[5] = False
        np.testing.assert_array_equal(inside, want)
        assert not fn(phi, inside, lo, hi)


def test_iterate_matches_py_func():
    image, truth = ellipse_scene()
    initial = np.roll(truth, (3, -3), axis=(0, 1))
    results = []
    for fn in (_k._iterate, _k._iterate.py_func):
        rd = _k.Redistance(initial.shape, reach(1.2))
        phi = np.empty(initial.shape)
        rd(np.where(initial, -0.5, 0.5), phi)
        lo, hi = np.empty(N, np.int64), np.empty(N, np.int64)
        rd.near_columns(lo, hi)
        inside = initial.copy()
        scratch = (
            cv2.integral(image, sdepth=cv2.CV_64F),
            *(np.empty((N + 1, N + 1)) for _ in range(2)),
            *(np.empty((N, N)) for _ in range(2)),
            np.empty((N, N + 1), dtype=np.int32),
            np.empty((N, N)),
            rd.foot, rd.is_front, rd.front_cols, rd.front_count,
        )  # fmt: skip
        active = np.array([5, 75, 5, 75], dtype=np.int64)
        done = fn(
            phi, inside, lo, hi, image, *scratch, 9, 1.2, 0.2, True, active, 3.0, rd.window,
            4, PATIENCE, 0,
        )  # fmt: skip
        results.append((phi, inside, lo, hi, done))
    for a, b in zip(*results, strict=True):
        np.testing.assert_array_equal(a, b)


# --- refine -----------------------------------------------------------------------------------


@pytest.mark.parametrize("energy", ["mean_separation", "chan_vese"])
@pytest.mark.parametrize(
    "start",
    ["shrunk4", "grown4", "shifted3"],
)
def test_recovers_the_ellipse_within_a_pixel(energy, start):
    """Within a pixel of the truth (measured: Hausdorff 0.25-0.32 px either way).

    Measured on this scene (noise 0.05, seed 7): IoU 0.987-0.991, 9-14 misclassified pixels,
    every one with its centre within 0.17 px of the ellipse, 28-47 iterations.
    """
    image, truth = ellipse_scene()
    initial = {
        "shrunk4": ndi.binary_erosion(truth, iterations=4),
        "grown4": ndi.binary_dilation(truth, iterations=4),
        "shifted3": np.roll(truth, (3, -3), axis=(0, 1)),
    }[start]
    result = refine(image, initial, replace(LONG, energy=energy))
    assert len(result.contours) == 1
    found_to_true, true_to_found = hausdorff(result)
    assert found_to_true < 0.5 and true_to_found < 0.5
    iou = (result.mask & truth).sum() / (result.mask | truth).sum()
    assert iou > 0.98
    # Every misclassified pixel straddles the true boundary (centre within 0.5 px of it).
    wrong = np.argwhere(result.mask ^ truth)[:, ::-1].astype(np.float64)
    assert wrong.size and cKDTree(true_boundary()).query(wrong)[0].max() < 0.5
    assert result.iterations < LONG.iterations  # stopped early, after PATIENCE still iterations
    # Where the energy pushes one way only, the mask only moves that way.
    if start == "shrunk4":
        assert np.all(result.mask[initial])
    if start == "grown4":
        assert not np.any(result.mask[~initial])


@pytest.mark.parametrize("energy", ["mean_separation", "chan_vese"])
def test_start_on_the_true_boundary_stays_there(energy):
    image, truth = ellipse_scene(noise=0.1)
    result = refine(image, truth, replace(LONG, energy=energy))
    found_to_true, true_to_found = hausdorff(result)
    assert found_to_true < 1.0 and true_to_found < 1.0  # measured 0.50-0.65 px at noise 0.1
    moved = np.argwhere(result.mask ^ truth)[:, ::-1].astype(np.float64)
    assert cKDTree(true_boundary()).query(moved)[0].max() < 1.0


def test_sign_convention_force_pulls_outward_inside_the_object():
    """phi < 0 inside: F < 0 (grow) on the object's pixels, F > 0 (shrink) on background ones.

    Contour 3 px inside (outside) the noise-free ellipse: every band pixel of pure object
    (background) intensity must be pulled in (pushed out) by both energies. Pixels on the
    ellipse's anti-aliased edge are left out: there the energy decides, not the convention.
    """
    image, truth = ellipse_scene(noise=0.0)
    cases = (
        (ndi.binary_erosion(truth, iterations=3), 0.7, -1.0),
        (ndi.binary_dilation(truth, iterations=3), 0.3, 1.0),
    )
    for mask, level, sign in cases:
        phi = np.empty(mask.shape)
        _k.Redistance(mask.shape, reach(1.2))(np.where(mask, -0.5, 0.5), phi)
        sums = integrals(image, phi)
        active = np.array([0, N, 0, N], dtype=np.int64)
        pure = (np.abs(phi) <= 1.2) & (np.abs(image - level) < 1e-9)
        assert pure.sum() > 100
        for chan_vese in (False, True):
            force, _, new, _ = run_band_update(
                _k._band_update, phi, image, sums, 9, chan_vese, active
            )
            assert np.all(np.sign(force[pure]) == sign)
            assert np.sign(np.median(new[pure] - phi[pure])) == sign


def test_curvature_alone_rounds_a_square_from_the_corners():
    """Flat feature (F = 0): curvature alone only removes pixels, corners first.

    ``+alpha kappa`` with kappa > 0 where the inside is convex is curve shortening.
    """
    image = np.full((40, 40), 0.5)
    square = np.zeros((40, 40), dtype=bool)
    square[10:30, 10:30] = True
    result = refine(image, square, LevelSetConfig(iterations=8))
    lost = square & ~result.mask
    assert not np.any(result.mask & ~square)
    assert lost.any()
    assert lost[10, 10] and lost[10, 29] and lost[29, 10] and lost[29, 29]
    assert not lost[10, 20] and not lost[20, 10]  # straight sides stay (kappa = 0)


def test_only_the_region_of_interest_changes():
    image, truth = ellipse_scene()
    image[2:10, 2:10] = 5.0  # a bright spot far from the mask: must be ignored
    initial = ndi.binary_erosion(truth, iterations=6)
    cfg = replace(LONG, margin=2)
    result = refine(image, initial, cfg)
    rows, cols = np.nonzero(initial)
    box = np.zeros_like(initial)
    box[rows.min() - 2 : rows.max() + 3, cols.min() - 2 : cols.max() + 3] = True
    assert not np.any(result.mask & ~box)
    assert result.mask.sum() > initial.sum()
    outside_roi = np.ones_like(initial)
    outside_roi[rows.min() - 11 : rows.max() + 12, cols.min() - 11 : cols.max() + 12] = False
    assert np.all(result.phi[outside_roi] == reach(cfg.band))


def test_blob_touching_the_image_border():
    image, truth = ellipse_scene()
    image, truth = image[:, 25:], truth[:, 25:]  # ellipse cut by the left border
    result = refine(image, ndi.binary_erosion(truth, iterations=3), LONG)
    iou = (result.mask & truth).sum() / (result.mask | truth).sum()
    assert iou > 0.97
    assert result.phi.dtype == np.float32 and result.phi.shape == truth.shape
    np.testing.assert_array_equal(result.phi <= 0, result.mask)


def test_transposed_and_flipped_inputs_give_transposed_and_flipped_results():
    """The scheme has no preferred axis or direction (inputs are non-contiguous views)."""
    image, truth = ellipse_scene()
    initial = np.roll(truth, (3, -3), axis=(0, 1))
    ref = refine(image, initial, LONG)
    for fwd in (np.transpose, np.flipud, np.fliplr):
        other = refine(fwd(image), fwd(initial), LONG)
        np.testing.assert_array_equal(fwd(other.mask), ref.mask)
        np.testing.assert_array_equal(fwd(other.phi), ref.phi)
        assert other.iterations == ref.iterations


def test_truncation_does_not_change_the_result(monkeypatch):
    """phi truncated at 3 px (default band) gives the same masks as at 6 px (search window 5)."""
    image, truth = ellipse_scene()
    initial = np.roll(truth, (3, -3), axis=(0, 1))
    default = refine(image, initial, LONG)
    monkeypatch.setattr(levelset, "reach", lambda band: 6)
    wide = refine(image, initial, LONG)
    np.testing.assert_array_equal(wide.mask, default.mask)
    assert wide.iterations == default.iterations
    # Wider windows offer more tangent lines: values near the front move by <= 0.06 px.
    near = np.abs(default.phi) < 2.6
    np.testing.assert_allclose(wide.phi[near], default.phi[near], atol=0.1)


def test_empty_mask_stays_empty_and_callback_is_not_called():
    image, _ = ellipse_scene()
    calls = []
    result = refine(image, np.zeros((N, N), dtype=bool), LONG, lambda i, m: calls.append(i))
    assert not result.mask.any() and result.iterations == 0 and result.contours == []
    assert calls == []
    assert result.phi.dtype == np.float32 and np.all(result.phi > 0)


def test_callback_once_per_iteration_with_the_current_mask():
    image, truth = ellipse_scene()
    seen = []
    cfg = LevelSetConfig(iterations=7)
    result = refine(
        image, ndi.binary_erosion(truth, iterations=4), cfg, lambda i, m: seen.append((i, m))
    )
    assert result.iterations == 7
    assert [i for i, _ in seen] == list(range(1, 8))
    assert all(m.dtype == np.bool_ and m.shape == (N, N) for _, m in seen)
    np.testing.assert_array_equal(seen[-1][1], result.mask)
    assert seen[0][1] is not seen[1][1]


def test_early_stop_after_patience_still_iterations():
    image = np.full((40, 40), 0.5)
    mask = np.zeros((40, 40), dtype=bool)
    mask[10:30, 10:30] = True
    seen = []
    result = refine(image, mask, replace(LONG, alpha=0.0), lambda i, m: seen.append(i))
    assert result.iterations == PATIENCE == len(seen)
    np.testing.assert_array_equal(result.mask, mask)


def test_result_fields_and_integer_feature():
    image, truth = ellipse_scene(noise=0.0)
    grey = np.round(image * 200).astype(np.uint8)
    initial = ndi.binary_erosion(truth, iterations=2)
    a = refine(grey, initial)
    b = refine(grey.astype(np.float32), initial)
    np.testing.assert_array_equal(a.mask, b.mask)
    assert a.mask.dtype == np.bool_ and a.phi.dtype == np.float32
    assert 1 <= a.iterations <= LevelSetConfig().iterations  # may stop early once settled
    np.testing.assert_array_equal(a.phi <= 0, a.mask)
    for line in a.contours:
        assert line.ndim == 2 and line.shape[1] == 2 and line.dtype == np.float64
        np.testing.assert_array_equal(line[0], line[-1])  # closed
    # Contour vertices lie on the zero level set (x = column, y = row).
    pts = np.concatenate(a.contours)
    phi_at = ndi.map_coordinates(a.phi.astype(np.float64), [pts[:, 1], pts[:, 0]], order=1)
    assert np.abs(phi_at).max() < 0.15


@pytest.mark.parametrize(
    ("feature", "initial", "field", "words"),
    [
        (np.zeros((8, 8, 3)), np.zeros((8, 8), bool), "feature", "2-D"),
        (np.zeros((8, 8)), np.zeros((8, 9), bool), "initial", "(8, 8)"),
        (np.zeros((8, 8)), np.zeros((8, 8), np.uint8), "initial", "bool"),
        (np.zeros((8, 8), bool), np.zeros((8, 8), bool), "feature", "dtype bool"),
        (np.zeros((8, 8), complex), np.zeros((8, 8), bool), "feature", "complex"),
    ],
)
def test_bad_inputs_are_named(feature, initial, field, words):
    with pytest.raises(InputError, match=words) as info:
        refine(feature, initial)
    assert info.value.field == field


def test_non_finite_feature_in_the_roi_is_refused():
    image, truth = ellipse_scene()
    image[40, 40] = np.nan
    with pytest.raises(InputError, match="1 NaN or infinite"):
        refine(image, truth)
    image[40, 40] = 0.5
    image[0, 0] = np.nan  # outside the region of interest: never read
    refine(image, truth, LevelSetConfig(margin=2))


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"energy": "yezzi"}, "levelset.energy"),
        ({"radius": 0}, "levelset.radius"),
        ({"iterations": -1}, "levelset.iterations"),
        ({"margin": 1.5}, "levelset.margin"),
        ({"alpha": float("nan")}, "levelset.alpha"),
        ({"band": 0.5}, "levelset.band"),
    ],
)
def test_bad_settings_are_named(change, field):
    image, truth = ellipse_scene()
    with pytest.raises(InputError) as info:
        refine(image, truth, replace(LevelSetConfig(), **change))
    assert info.value.field == field


@pytest.mark.parametrize("energy", ["mean_separation", "chan_vese"])
@pytest.mark.parametrize("start", ["shrunk4", "grown4", "shifted3", "left_border", "corner"])
def test_box_and_narrow_band_equal_the_whole_image_computation(energy, start):
    """The region of interest and the narrow band change nothing, bit for bit."""
    image, truth = ellipse_scene()
    if start == "left_border":
        image, truth = image[:, 25:], truth[:, 25:]  # the ellipse cut by the left border
    if start == "corner":
        image, truth = image[22:, 25:], truth[22:, 25:]  # cut by the top and left borders
    initial = {
        "shrunk4": lambda m: ndi.binary_erosion(m, iterations=4),
        "grown4": lambda m: ndi.binary_dilation(m, iterations=4),
        "shifted3": lambda m: np.roll(m, (3, -3), axis=(0, 1)),
        "left_border": lambda m: ndi.binary_erosion(m, iterations=3),
        "corner": lambda m: ndi.binary_dilation(m, iterations=2),
    }[start](truth)
    assert_same_as_whole_image(image, initial, replace(LONG, energy=energy, margin=5))
