"""Localized level set kernels: band update, curvature, re-distancing, integral images, near
columns and the fused iteration, each against its py_func and a NumPy reference.

The NumPy references follow ``localized_seg.m`` (Lankton 2008) point by point: explicit window
slices per band pixel for u, v, A_in, A_out, and whole-array central differences for kappa.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from levelset_helpers import N, all_columns, ellipse_scene, integrals, run_band_update
from scipy import ndimage as ndi

from humantrack.silhouette import _levelset_kernels as _k
from humantrack.silhouette.levelset import PATIENCE, reach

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


# --- kernels ----------------------------------------------------------------------------------


def kernel_inputs(seed: int = 3, shape=(40, 46)):
    """A perturbed signed distance of a disk, a noisy feature and the integral images."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    phi = np.hypot(xx - 21.3, yy - 18.8) - 11.0 + 0.3 * np.sin(xx / 3.0)
    image = 0.3 + 0.4 * (np.hypot(xx - 23, yy - 20) < 12) + 0.05 * rng.standard_normal(shape)
    return phi, image, integrals(image, phi)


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
