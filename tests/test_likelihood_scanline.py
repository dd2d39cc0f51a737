"""Scan-line silhouette counts: kernels against py_func and against drawn masks, exactly."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest
from scipy.spatial import ConvexHull, QhullError

from humantrack import cones
from humantrack.body import N_DOF, BodyShape, forward_kinematics
from humantrack.body.kinematics import PartPoses
from humantrack.body.layout import dof_index, lower_limits, upper_limits
from humantrack.camera import Camera, humaneva_like_rig
from humantrack.cones import cone_arrays
from humantrack.cones._projection_kernels import _pixel
from humantrack.likelihood import _counting_kernels
from humantrack.likelihood.counting import multiview_counts, prepare_silhouettes
from humantrack.likelihood.silhouette import (
    pose_overlap_counts,
    row_bits,
    view_costs,
)
from humantrack.render.rasterize import (
    block_downsample,
    camera_parameters,
    rasterize_poses,
    render_masks,
    ring_samples,
    scaled_size,
)

SCALES = (1, 2, 4)


def _standing() -> np.ndarray:
    x = np.zeros(N_DOF)
    x[dof_index("root_tz")] = 950.0
    return x


def _random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    """Poses of every kind: in the capture area, partly or wholly outside the images, near and
    behind cameras (parts closer than the near plane are not drawn), anywhere in the limits."""
    lo, hi = lower_limits(), upper_limits()
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    x = lo + rng.random((n, N_DOF)) * (hi - lo)
    x[:, 0:2] = rng.normal(0.0, 1800.0, (n, 2))
    x[:, 2] = rng.normal(950.0, 400.0, n)
    x[:, 3:6] = rng.uniform(-np.pi, np.pi, (n, 3))
    # A quarter of them close to a camera centre, some parts behind it.
    centres = np.array([-c.R.T @ c.t for c in humaneva_like_rig()])
    near = rng.random(n) < 0.25
    x[near, 0:3] = centres[rng.integers(0, 4, near.sum())] + rng.normal(0.0, 400.0, (near.sum(), 3))
    return x


def _numpy_counts(masks: np.ndarray, silhouette: np.ndarray) -> np.ndarray:
    """Independent NumPy counts of drawn masks (N, h, w) against a silhouette (h, w)."""
    return np.stack(
        [masks.sum(axis=(1, 2)), np.logical_and(masks, silhouette[None]).sum(axis=(1, 2))],
        axis=1,
    ).astype(np.int64)


def _kernel_args(poses: PartPoses, shape: BodyShape, cameras, scale: int, silhouettes, k=16):
    """Arguments of the multi-view kernels up to (not including) ``n_chunks`` / ``out``."""
    views = prepare_silhouettes(cameras, silhouettes, scale)
    ends, axes, radii = cone_arrays(shape)
    return (
        np.ascontiguousarray(poses.rotations),
        np.ascontiguousarray(poses.origins),
        ends,
        axes,
        radii,
        np.stack([camera_parameters(c) for c in cameras]),
        float(scale),
        ring_samples(k),
        views.bits,
        views.sizes,
    )


def _small_camera(cam: Camera) -> Camera:
    """The camera with a smaller image (3/4 of the width, 1/2 of the height, same centre
    offset): views of different sizes share the kernel's padded prefix array."""
    w, h = cam.size
    return Camera(f"{cam.name}-small", (3 * w // 4, h // 2), cam.K, cam.dist, cam.R, cam.t)


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(11)
    shape = BodyShape()
    cameras = humaneva_like_rig()
    states = _random_states(rng, 120)
    states[:4] = _standing()  # and a few ordinary poses
    states[1, dof_index("root_tx")] += 200.0
    # Full-resolution silhouettes: a person (another pose) plus noise blobs, and an empty one.
    person = _standing()
    person[dof_index("hip_l_flexion")] = 0.6
    full = []
    for k, cam in enumerate(cameras):
        mask = render_masks(person, shape, cam, 1)[0]
        mask |= rng.random(mask.shape) < 0.05
        full.append(mask if k != 3 else np.zeros_like(mask))
    return shape, cameras, states, forward_kinematics(states, shape), full


@pytest.mark.parametrize("scale", SCALES)
def test_counts_equal_drawn_masks_exactly(scene, scale: int) -> None:
    shape, cameras, _, poses, full = scene
    smalls = [block_downsample(m, scale) for m in full]
    expected = np.stack(
        [
            _numpy_counts(rasterize_poses(poses, shape, cam, scale), small)
            for cam, small in zip(cameras, smalls, strict=True)
        ],
        axis=1,
    )
    for k, (cam, small) in enumerate(zip(cameras, smalls, strict=True)):
        got = pose_overlap_counts(poses, shape, cam, small, scale)
        np.testing.assert_array_equal(got, expected[:, k], err_msg=f"{cam.name} 1/{scale}")
    views = prepare_silhouettes(cameras, smalls, scale)
    for parallel in (False, True):
        got = multiview_counts(poses, shape, cameras, views, parallel=parallel)
        np.testing.assert_array_equal(got, expected)
    # Both compiles, whatever the batch size.
    args = _kernel_args(poses, shape, cameras, scale, smalls)
    for chunks in (1, 3, 1000):
        out = np.zeros_like(expected)
        _counting_kernels._multiview_counts(*args, chunks, out)
        np.testing.assert_array_equal(out, expected)
    # The poses cover every case: some invisible in a view, some cut by the border.
    h, w = scaled_size(cameras[0], scale)
    masks = rasterize_poses(poses, shape, cameras[0], scale)
    area = masks.sum(axis=(1, 2))
    border = masks[:, 0].any(1) | masks[:, -1].any(1) | masks[:, :, 0].any(1)
    assert (area == 0).any() and (area > 0).any() and border.any()


@pytest.mark.parametrize("ring_points", [6, 8, 12])
def test_other_ring_sizes_and_mixed_image_sizes_equal_drawn_masks(scene, ring_points) -> None:
    shape, cameras, _, poses, full = scene
    rig = [cameras[0], _small_camera(cameras[1]), cameras[2]]
    smalls = [
        block_downsample(full[0], 2),
        block_downsample(full[1][: rig[1].size[1], : rig[1].size[0]], 2),
        block_downsample(full[2], 2),
    ]
    views = prepare_silhouettes(rig, smalls, 2)
    got = multiview_counts(poses, shape, rig, views, ring_points)
    for k, (cam, small) in enumerate(zip(rig, smalls, strict=True)):
        masks = rasterize_poses(poses, shape, cam, 2, ring_points=ring_points)
        np.testing.assert_array_equal(got[:, k], _numpy_counts(masks, small), err_msg=cam.name)
    # A coarser ring draws a different polygon, within 1/K of the area (measured here: 6 points
    # up to +14%, 8 points +6%, 12 points +5%, medians +3.0, +1.7 and +0.4%).
    if ring_points != 16:
        area16 = rasterize_poses(poses, shape, rig[0], 2).sum(axis=(1, 2))
        area_k = got[:, 0, 0]
        assert not np.array_equal(area_k, area16)
        seen = area16 > 200
        assert np.all(np.abs(area_k[seen] - area16[seen]) < area16[seen] / ring_points)


def test_kernels_match_py_func(scene) -> None:
    shape, cameras, _, poses, full = scene
    scale = 4
    few = PartPoses(poses.rotations[:12], poses.origins[:12])
    smalls = [block_downsample(m, scale) for m in full]
    args = _kernel_args(few, shape, cameras, scale, smalls)
    expected = np.zeros((12, len(cameras), 2), dtype=np.int64)
    _counting_kernels._multiview_counts(*args, 2, expected)
    for kernel, extra in (
        (_counting_kernels._multiview_counts.py_func, (2,)),
        (_counting_kernels._multiview_counts_serial.py_func, ()),
        (_counting_kernels._multiview_counts_serial, ()),
    ):
        out = np.zeros_like(expected)
        kernel(*args, *extra, out)
        np.testing.assert_array_equal(out, expected)
    # The pieces, one state and view at a time, through their Python bodies.
    ends, axes, radii = args[2:5]
    ring = args[7]
    local = cones.local_rings(ends, axes, radii, ring)
    np.testing.assert_array_equal(cones.local_rings.py_func(ends, axes, radii, ring), local)
    m = local.shape[2]
    cam = args[5][1]
    sil = row_bits(smalls[1])
    h, w = smalls[1].shape
    mt = np.empty(12)
    for s in range(12):
        bits = np.zeros_like(sil)
        wlo, whi = np.full(h, sil.shape[1], np.int64), np.full(h, -1, np.int64)
        top, bottom = h, -1
        for p in range(15):
            pts = np.zeros((3, m))
            cones.compose.py_func(few.rotations[s, p], few.origins[s, p], cam, mt)
            got = cones.project_rings.py_func(mt, local[p], cam, 4.0, pts)
            pts_jit = np.zeros_like(pts)
            assert got == cones.project_rings(mt, local[p], cam, 4.0, pts_jit)
            np.testing.assert_array_equal(pts, pts_jit)
            near, vmin, vmax = got
            if near < cones.NEAR_MM:
                continue
            assert (vmin, vmax) == (pts[1].min(), pts[1].max())
            lo, hi = np.full(h, np.inf), np.full(h, -np.inf)
            work = (np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m // 2))
            r0, r1 = cones.cone_extent.py_func(pts, m // 2, vmin, vmax, h, lo, hi, *work)
            lo_j, hi_j = np.full(h, np.inf), np.full(h, -np.inf)
            got_j = cones.cone_extent(pts, m // 2, vmin, vmax, h, lo_j, hi_j, *work)
            assert (r0, r1) == got_j
            np.testing.assert_array_equal(lo[r0 : r1 + 1], lo_j[r0 : r1 + 1])
            np.testing.assert_array_equal(hi[r0 : r1 + 1], hi_j[r0 : r1 + 1])
            outside = np.ones(h, bool)
            outside[r0 : r1 + 1] = False  # rows it does not return stay as they came
            assert (lo_j[outside] == np.inf).all() and (hi_j[outside] == -np.inf).all()
            for r in range(r0, r1 + 1):
                c0, c1 = cones.index_span.py_func(lo[r], hi[r], w)
                assert (c0, c1) == cones.index_span(lo[r], hi[r], w)
                ref = (max(np.ceil(lo[r]), 0), min(np.floor(hi[r]), w - 1))
                assert (c0, c1) == ref if ref[0] <= ref[1] else c0 > c1  # the same, or none
                if c0 <= c1:
                    _counting_kernels._set_bits.py_func(bits, r, c0, c1)
                    wlo[r] = min(wlo[r], c0 >> 6)
                    whi[r] = max(whi[r], c1 >> 6)
            if r0 <= r1:
                top, bottom = min(top, r0), max(bottom, r1)
        union = np.unpackbits(bits.view(np.uint8), axis=1, bitorder="little")[:, :w] > 0
        got = _counting_kernels._union_counts.py_func(
            bits.copy(), sil, top, bottom, wlo.copy(), whi.copy()
        )
        assert got == _counting_kernels._union_counts(bits, sil, top, bottom, wlo, whi)
        assert got == tuple(expected[s, 1])
        assert got == (union.sum(), (union & smalls[1]).sum())
        assert not bits.any() and (wlo == sil.shape[1]).all() and (whi == -1).all()


def _hull_pixels(pts: np.ndarray, h: int, w: int) -> np.ndarray | None:
    """Independent: pixel centres inside the Qhull hull of the points (2, n), by half-plane
    tests over the image (None when the points are collinear)."""
    try:
        hull = ConvexHull(pts.T)
    except QhullError:
        return None
    rows, cols = np.mgrid[0:h, 0:w]
    grid = np.stack([cols.ravel(), rows.ravel()], axis=1).astype(float)
    inside = np.all(grid @ hull.equations[:, :2].T + hull.equations[:, 2] <= 1e-9, axis=1)
    return inside.reshape(h, w)


def _span_pixels(pts: np.ndarray, k: int, h: int, w: int) -> np.ndarray:
    lo, hi = np.full(h, np.inf), np.full(h, -np.inf)
    vmin, vmax = pts[1].min(), pts[1].max()
    work = (np.empty(2 * k, np.int64), np.empty(2 * k, np.int64), np.empty(k))
    r0, r1 = cones.cone_extent(pts, k, vmin, vmax, h, lo, hi, *work)
    out = np.zeros((h, w), bool)
    for r in range(r0, r1 + 1):
        c0, c1 = cones.index_span(lo[r], hi[r], w)
        out[r, c0 : c1 + 1] = True
    return out


@pytest.mark.parametrize("k", [3, 8, 16])
def test_cone_spans_equal_the_hull_of_the_ring_points(k: int) -> None:
    """Cones of every kind (point ends, flat or zero rings, seen end-on, cut by the border):
    the spans from the outline edges against Qhull's hull of the same projected points."""
    rng = np.random.default_rng(5 + k)
    cam = camera_parameters(humaneva_like_rig()[2])
    ring = ring_samples(k)
    axes = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    h, w = 122, 164
    mt, pts = np.empty(12), np.empty((3, 2 * k))
    compared = 0
    for trial in range(300):
        ends = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, rng.choice([0.0, 300.0, 800.0])]]])
        radii = rng.uniform(0.0, 150.0, (1, 2, 2))
        radii[0, :, 1] = radii[0, :, 0] * rng.uniform(0.3, 1.0)  # ends similar, as in the body
        if trial % 5 == 0:
            radii[0, trial % 2] = 0.0  # a point end
        rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        org = rng.normal([0.0, 0.0, 900.0], 600.0)
        local = cones.local_rings(ends, axes, radii, ring)[0]
        cones.compose(rot, org, cam, mt)
        near = cones.project_rings(mt, local, cam, 4.0, pts)[0]
        if near < cones.NEAR_MM:
            continue
        got = _span_pixels(pts, k, h, w)
        ref = _hull_pixels(pts[:2], h, w)
        if ref is None:
            assert got.sum() <= h  # a segment: at most a pixel centre per row
            continue
        compared += 1
        # The lens model bends the rings slightly: at most a pixel apart.
        assert np.count_nonzero(got != ref) <= 1, trial
    assert compared > 200


def test_far_off_points_cannot_overflow_the_row_and_column_bounds() -> None:
    """A cone whose far ring projects to v ~ 1e25 (a point near the camera plane, off-axis,
    through the lens polynomial): the near ring's rows keep their narrow spans, and far-off
    column bounds give no columns or the whole row, never a wrapped integer."""
    k, h, w = 4, 40, 60
    pts = np.zeros((3, 2 * k))
    angle = np.arange(k) * np.pi / 2
    pts[0, :k], pts[1, :k] = 30.0 + 2.0 * np.cos(angle), 10.0 + 2.0 * np.sin(angle)
    pts[0, k:], pts[1, k:] = 30.0 + 2.0 * np.cos(angle), 1e25 * (1.0 + 1e-3 * np.sin(angle))
    lo, hi = np.full(h, np.inf), np.full(h, -np.inf)
    work = (np.empty(2 * k, np.int64), np.empty(2 * k, np.int64), np.empty(k))
    for kernel in (cones.cone_extent, cones.cone_extent.py_func):
        lo[:], hi[:] = np.inf, -np.inf
        r0, r1 = kernel(pts, k, pts[1].min(), pts[1].max(), h, lo, hi, *work)
        assert (r0, r1) == (8, h - 1)
        assert np.all(lo[r0 : r1 + 1] >= 27.9) and np.all(hi[r0 : r1 + 1] <= 32.1)
    for kernel in (cones.index_span, cones.index_span.py_func):
        assert kernel(1e25, 2e25, w) == (w, w - 1)  # right of the image: none
        c0, c1 = kernel(-1e25, -1e24, w)
        assert c0 > c1  # left of the image: none
        assert kernel(-1e25, 1e25, w) == (0, w - 1)
        c0, c1 = kernel(np.inf, -np.inf, w)  # a row no edge met
        assert c0 > c1


@nb.njit(cache=False)
def _popcounts(words: np.ndarray) -> np.ndarray:
    out = np.empty(words.size, np.int64)
    for i in range(words.size):
        out[i] = _counting_kernels._popcount(words[i])
    return out


def test_bit_helpers_match_numpy() -> None:
    rng = np.random.default_rng(3)
    words = rng.integers(0, 2**63, 300, dtype=np.uint64) * np.uint64(2)
    words += rng.integers(0, 2, 300, dtype=np.uint64)
    words[:3] = [0, 2**64 - 1, 2**63]
    counted = _popcounts(words)  # compiled: LLVM's ctpop
    for x, got in zip(words, counted, strict=True):
        expected = int(np.unpackbits(np.array([x]).view(np.uint8)).sum())
        assert got == expected == _counting_kernels._popcount(x)  # and the Python body
    for n_words in (1, 3):
        for _ in range(200):
            first = int(rng.integers(0, 64 * n_words))
            last = int(rng.integers(first, 64 * n_words))
            rows = np.zeros((2, n_words), np.uint64)
            rows[1, 0] = np.uint64(1)  # bits already set stay set
            _counting_kernels._set_bits(rows, 1, first, last)
            assert not rows[0].any()
            row = rows[1]
            cols = np.unpackbits(row.view(np.uint8), bitorder="little") > 0
            want = np.zeros(64 * n_words, bool)
            want[first : last + 1] = True
            want[0] = True
            np.testing.assert_array_equal(cols, want)
            py_rows = np.zeros((2, n_words), np.uint64)
            py_rows[1, 0] = np.uint64(1)
            _counting_kernels._set_bits.py_func(py_rows, 1, first, last)
            np.testing.assert_array_equal(py_rows[1], row)
    s = rng.random((5, 130)) < 0.5
    bits = row_bits(s)
    assert bits.shape == (5, 3) and bits.dtype == np.uint64
    np.testing.assert_array_equal(
        np.unpackbits(bits.view(np.uint8), axis=1, bitorder="little")[:, :130] > 0, s
    )
    assert not (np.unpackbits(bits.view(np.uint8), axis=1, bitorder="little")[:, 130:]).any()


def test_composed_projection_matches_numpy_camera(scene) -> None:
    """The composed camera-from-part transform and the lens model against Camera.project, and
    the fused projection loop against the per-point lens function, to the bit."""
    shape, cameras, _, poses, _ = scene
    rng = np.random.default_rng(2)
    cam = cameras[0]
    packed = camera_parameters(cam)
    mt = np.empty(12)
    for s, p in zip(rng.integers(0, 4, 10), rng.integers(0, 15, 10), strict=True):
        rot, org = poses.rotations[s, p], poses.origins[s, p]
        cones.compose(rot, org, packed, mt)
        local = rng.normal(0.0, 100.0, (3, 6))
        world = (rot @ local).T + org
        for f in (1.0, 4.0):
            pts = np.empty((3, 6))
            cones.project_rings(mt, local, packed, f, pts)
            camera_frame = world @ cam.R.T + cam.t
            np.testing.assert_allclose(pts[2], camera_frame[:, 2], rtol=0, atol=1e-9)
            pixels = (cam.project(world) - 0.5 * (f - 1.0)) / f
            np.testing.assert_allclose(pts[:2].T, pixels, rtol=0, atol=1e-6)
            for i in range(6):
                # The camera frame point term by term in the loop's order, then the per-point
                # lens function in Python: the fused loop must give the same bits.
                lx, ly, lz = local[:, i]
                xc = mt[0] * lx + mt[1] * ly + mt[2] * lz + mt[9]
                yc = mt[3] * lx + mt[4] * ly + mt[5] * lz + mt[10]
                zc = mt[6] * lx + mt[7] * ly + mt[8] * lz + mt[11]
                assert _pixel.py_func(packed, xc, yc, zc, f) == tuple(pts[:2, i])
                assert zc == pts[2, i]


@pytest.mark.parametrize("scale", SCALES)
def test_view_costs_scanline_is_bit_identical_to_masks(scene, scale: int) -> None:
    shape, cameras, states, _, full = scene
    small = [block_downsample(m, scale) for m in full]
    for silhouettes in (full, small, {c.name: m for c, m in zip(cameras, small, strict=True)}):
        fast = view_costs(states, shape, cameras, silhouettes, scale)
        ref = view_costs(states, shape, cameras, silhouettes, scale, method="masks")
        np.testing.assert_array_equal(fast, ref)
    # The empty view: every particle costs w_m2i.
    np.testing.assert_array_equal(fast[:, 3], 0.5)


def test_prepared_silhouette_sees_changes_in_place(scene) -> None:
    shape, cameras, states, _, full = scene
    mask = block_downsample(full[0], 4).copy()
    before = view_costs(states[:5], shape, cameras[:1], [mask], 4)
    mask[:] = ~mask
    after = view_costs(states[:5], shape, cameras[:1], [mask], 4)
    np.testing.assert_array_equal(
        after, view_costs(states[:5], shape, cameras[:1], [mask], 4, method="masks")
    )
    assert not np.array_equal(before, after)


def test_row_bits_and_errors(scene) -> None:
    shape, cameras, _, poses, _ = scene
    s = np.array([[1, 0, 1, 1], [0, 0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(row_bits(s), np.array([[13], [0]], np.uint64))
    with pytest.raises(ValueError, match="silhouette"):
        row_bits(s.astype(np.uint8))
    small = np.zeros(scaled_size(cameras[0], 4), bool)
    with pytest.raises(ValueError, match="silhouette"):
        pose_overlap_counts(poses, shape, cameras[0], small, 2)
    with pytest.raises(ValueError, match="poses"):
        pose_overlap_counts(
            PartPoses(poses.rotations[:, :3], poses.origins[:, :3]), shape, cameras[0], small
        )
    with pytest.raises(ValueError, match="method"):
        view_costs(_standing(), shape, cameras, [small] * 4, 4, method="fast")
    views = prepare_silhouettes(cameras, [small] * 4, 4)
    with pytest.raises(ValueError, match="views"):
        multiview_counts(poses, shape, cameras[:2], views)
    with pytest.raises(ValueError, match="ring_points"):
        multiview_counts(poses, shape, cameras, views, ring_points=2)
    with pytest.raises(ValueError, match="ring_points"):
        rasterize_poses(poses, shape, cameras[0], 4, ring_points=0)
    with pytest.raises(ValueError, match="C2"):
        prepare_silhouettes(cameras, [small, np.zeros((5, 5), bool), small, small], 4)
