"""Scan-line silhouette counts: kernels against py_func and against drawn masks, exactly."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body import N_DOF, BodyShape, forward_kinematics
from humantrack.body.kinematics import PartPoses
from humantrack.body.layout import dof_index, lower_limits, upper_limits
from humantrack.camera import humaneva_like_rig
from humantrack.likelihood import _scanline
from humantrack.likelihood.silhouette import (
    pose_overlap_counts,
    row_prefix_sums,
    view_costs,
)
from humantrack.render import _kernels as render_kernels
from humantrack.render.rasterize import (
    _cone_arrays,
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


def _kernel_args(poses: PartPoses, shape: BodyShape, camera, scale: int, silhouette):
    ends, axes, radii = _cone_arrays(shape)
    return (
        np.ascontiguousarray(poses.rotations),
        np.ascontiguousarray(poses.origins),
        ends,
        axes,
        radii,
        camera_parameters(camera),
        float(scale),
        ring_samples(),
        row_prefix_sums(silhouette),
    )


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
    for cam, mask in zip(cameras, full, strict=True):
        small = block_downsample(mask, scale)
        expected = _numpy_counts(rasterize_poses(poses, shape, cam, scale), small)
        got = pose_overlap_counts(poses, shape, cam, small, scale)
        np.testing.assert_array_equal(got, expected, err_msg=f"{cam.name} 1/{scale}")
        # Both compiles, whatever the batch size.
        args = _kernel_args(poses, shape, cam, scale, small)
        for chunks in (1, 3, 1000):
            out = np.zeros_like(got)
            _scanline._scanline_counts(*args, chunks, out)
            np.testing.assert_array_equal(out, expected)
        out = np.zeros_like(got)
        _scanline._scanline_counts_serial(*args, out)
        np.testing.assert_array_equal(out, expected)
    # The poses cover every case: some invisible in a view, some cut by the border.
    h, w = scaled_size(cameras[0], scale)
    masks = rasterize_poses(poses, shape, cameras[0], scale)
    area = masks.sum(axis=(1, 2))
    border = masks[:, 0].any(1) | masks[:, -1].any(1) | masks[:, :, 0].any(1)
    assert (area == 0).any() and (area > 0).any() and border.any()


def test_kernels_match_py_func(scene) -> None:
    shape, cameras, _, poses, full = scene
    cam, scale = cameras[1], 4
    few = PartPoses(poses.rotations[:12], poses.origins[:12])
    small = block_downsample(full[1], scale)
    args = _kernel_args(few, shape, cam, scale, small)
    expected = np.zeros((12, 2), dtype=np.int64)
    _scanline._scanline_counts(*args, 2, expected)
    for kernel, extra in (
        (_scanline._scanline_counts.py_func, (2,)),
        (_scanline._scanline_counts_serial.py_func, ()),
    ):
        out = np.zeros_like(expected)
        kernel(*args, *extra, out)
        np.testing.assert_array_equal(out, expected)
    # The pieces, one state at a time, through their Python bodies.
    ends, axes, radii = args[2:5]
    local = _scanline._local_rings(ends, axes, radii, args[7])
    np.testing.assert_array_equal(_scanline._local_rings.py_func(ends, axes, radii, args[7]), local)
    h, w = small.shape
    m = local.shape[1]
    for s in range(12):
        c0 = np.zeros((15, h), np.int32)
        c1 = np.zeros((15, h), np.int32)
        rows = np.zeros((15, 2), np.int64)
        for p in range(15):
            hull_a, hull_b = np.empty((m + 1, 2)), np.empty((m + 1, 2))
            pts, tmp = np.empty((m, 2)), np.empty((m, 2))
            n_fast = _scanline._part_hull_fast.py_func(
                few.rotations[s, p], few.origins[s, p], local[p], args[5], 4.0, pts, tmp, hull_a
            )
            n_ref, _ = render_kernels._part_hull(
                few.rotations[s, p], few.origins[s, p], ends[p], axes[p], radii[p], args[5],
                4.0, args[7], pts, hull_b,
            )  # fmt: skip
            assert n_fast == n_ref
            np.testing.assert_array_equal(hull_a[:n_fast], hull_b[:n_ref])
            lo, hi = np.empty(h), np.empty(h)
            rows[p] = _scanline._hull_spans.py_func(hull_a, n_fast, w, lo, hi, c0[p], c1[p])
        a, b = np.empty(15, np.int64), np.empty(15, np.int64)
        got = _scanline._union_counts.py_func(c0, c1, rows, args[8], a, b)
        assert got == _scanline._union_counts(c0, c1, rows, args[8], a, b)
        assert got == tuple(expected[s])


def test_fast_hull_equals_rasteriser_hull_on_degenerate_cones() -> None:
    """Cones with a point end (16 equal ring points), a flat or a zero ring, seen end-on."""
    rng = np.random.default_rng(5)
    cam = camera_parameters(humaneva_like_rig()[2])
    ring = ring_samples()
    m = 2 * len(ring)
    axes = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    for trial in range(200):
        ends = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, rng.choice([0.0, 300.0])]]])
        radii = rng.uniform(0.0, 80.0, (1, 2, 2))
        radii[0, trial % 2] = [0.0, 0.0] if trial % 3 else [radii[0, 0, 0], 0.0]
        rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        org = rng.normal([0.0, 0.0, 900.0], 500.0)
        local = _scanline._local_rings(ends, axes, radii, ring)[0]
        hull_a, hull_b = np.empty((m + 1, 2)), np.empty((m + 1, 2))
        pts, tmp = np.empty((m, 2)), np.empty((m, 2))
        for f in (1.0, 4.0):
            n_a = _scanline._part_hull_fast(rot, org, local, cam, f, pts, tmp, hull_a)
            n_b, _ = render_kernels._part_hull(
                rot, org, ends[0], axes[0], radii[0], cam, f, ring, pts, hull_b
            )
            assert n_a == n_b
            if n_a:
                np.testing.assert_array_equal(hull_a[: n_a + 1], hull_b[: n_b + 1])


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


def test_row_prefix_sums_and_errors(scene) -> None:
    shape, cameras, _, poses, _ = scene
    s = np.array([[1, 0, 1, 1], [0, 0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(row_prefix_sums(s), [[0, 1, 1, 2, 3], [0, 0, 0, 0, 0]])
    with pytest.raises(ValueError, match="silhouette"):
        row_prefix_sums(s.astype(np.uint8))
    small = np.zeros(scaled_size(cameras[0], 4), bool)
    with pytest.raises(ValueError, match="silhouette"):
        pose_overlap_counts(poses, shape, cameras[0], small, 2)
    with pytest.raises(ValueError, match="prefix"):
        pose_overlap_counts(poses, shape, cameras[0], small, 4, prefix=np.zeros((2, 2), np.int32))
    with pytest.raises(ValueError, match="poses"):
        pose_overlap_counts(
            PartPoses(poses.rotations[:, :3], poses.origins[:, :3]), shape, cameras[0], small
        )
    with pytest.raises(ValueError, match="method"):
        view_costs(_standing(), shape, cameras, [small] * 4, 4, method="fast")
