"""Tests of humantrack.likelihood: the bi-directional silhouette cost and the fusion of views."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body import N_DOF, BodyShape
from humantrack.body.layout import dof_index
from humantrack.camera import humaneva_like_rig
from humantrack.likelihood import (
    DEFAULT_WEIGHTS,
    ViewWeights,
    _silhouette_kernels,
    equal_weights,
    fuse_equal,
    fuse_weighted,
    overlap_counts,
    silhouette_costs,
    view_costs,
    view_weights,
)
from humantrack.render import _rasterize_kernels as render_kernels
from humantrack.render.rasterize import block_downsample as _block_downsample
from humantrack.render.rasterize import render_masks


def _reference_costs(m: np.ndarray, s: np.ndarray, w=(0.5, 0.5)) -> np.ndarray:
    """Slow NumPy reference with the documented empty-mask conventions."""
    out = []
    for mi in m:
        area = np.count_nonzero(mi)
        off = np.count_nonzero(np.logical_and(mi, np.logical_not(s)))
        uncovered = np.count_nonzero(np.logical_and(s, np.logical_not(mi)))
        t1 = off / area if area else 1.0
        t2 = uncovered / np.count_nonzero(s) if s.any() else 0.0
        out.append(w[0] * t1 + w[1] * t2)
    return np.array(out)


# --- kernel -----------------------------------------------------------------------------------


@pytest.mark.parametrize("density", [0.0, 0.05, 0.5, 1.0])
def test_kernel_matches_py_func_and_numpy(density: float) -> None:
    rng = np.random.default_rng(1)
    m = rng.random((23, 17, 29)) < density
    s = rng.random((17, 29)) < 0.3
    fm = m.reshape(23, -1).view(np.uint8)
    fs = s.reshape(-1).view(np.uint8)
    got = _silhouette_kernels._overlap_counts(fm, fs)
    np.testing.assert_array_equal(got, _silhouette_kernels._overlap_counts.py_func(fm, fs))
    ref = np.stack(
        [m.sum(axis=(1, 2)), np.logical_and(m, s[None]).sum(axis=(1, 2))], axis=1
    ).astype(np.int64)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(overlap_counts(m, s), ref)


def _numpy_costs(counts: np.ndarray, s_area: np.ndarray, w_m2i: float, w_i2m: float):
    """Independent NumPy form of the costs from counts (N, K, 2) and |S| (K,)."""
    m_area = counts[..., 0].astype(np.float64)
    inter = counts[..., 1].astype(np.float64)
    s_area = np.broadcast_to(s_area.astype(np.float64), m_area.shape)
    term1 = np.divide(m_area - inter, m_area, out=np.ones_like(m_area), where=m_area > 0)
    term2 = np.divide(s_area - inter, s_area, out=np.zeros_like(m_area), where=s_area > 0)
    return w_m2i * term1 + w_i2m * term2


def test_cost_kernel_matches_py_func_and_numpy() -> None:
    """The costs from counts, to the bit, with empty models and an empty silhouette."""
    rng = np.random.default_rng(4)
    s_area = np.array([500, 0, 37, 1200], dtype=np.int64)
    m_area = rng.integers(0, 900, (60, 4))
    m_area[:5] = 0
    inter = np.minimum(m_area, s_area) * rng.random((60, 4))
    counts = np.ascontiguousarray(np.stack([m_area, inter.astype(np.int64)], axis=2))
    for w in [(0.5, 0.5), (1.0, 0.0), (0.2, 0.8)]:
        got = np.empty((60, 4))
        _silhouette_kernels._bidirectional_costs(counts, s_area, *w, got)
        py = np.empty((60, 4))
        _silhouette_kernels._bidirectional_costs.py_func(counts, s_area, *w, py)
        np.testing.assert_array_equal(got, py)
        np.testing.assert_array_equal(got, _numpy_costs(counts, s_area, *w))
        assert np.all(got[:5, 1] == w[0])  # empty model, empty silhouette: term1 = 1, term2 = 0


def test_costs_match_numpy_reference_random() -> None:
    rng = np.random.default_rng(2)
    m = rng.random((40, 31, 37)) < rng.random((40, 1, 1))
    m[0] = False  # one empty model
    s = rng.random((31, 37)) < 0.4
    for w in [DEFAULT_WEIGHTS, (1.0, 0.0), (0.2, 0.8)]:
        np.testing.assert_allclose(silhouette_costs(m, s, w), _reference_costs(m, s, w), rtol=1e-14)


def test_hand_computed_small_masks() -> None:
    s = np.zeros((4, 4), bool)
    s[1:3, 1:3] = True  # |S| = 4
    m = np.zeros((2, 4, 4), bool)
    m[0, 1:3, 1:4] = True  # |M| = 6, |M and S| = 4: off = 2/6, uncovered = 0/4
    m[1, 1, 1] = True  # |M| = 1, |M and S| = 1: off = 0/1, uncovered = 3/4
    np.testing.assert_array_equal(overlap_counts(m, s), [[6, 4], [1, 1]])
    got = silhouette_costs(m, s)
    np.testing.assert_allclose(got, [0.5 * 2 / 6, 0.5 * 3 / 4], rtol=1e-15)
    np.testing.assert_allclose(silhouette_costs(m, s, (0.25, 0.75)), [0.25 / 3, 0.75 * 0.75])


def test_equal_is_zero_and_disjoint_is_maximum() -> None:
    rng = np.random.default_rng(3)
    s = rng.random((20, 30)) < 0.5
    m = np.stack([s, ~s])
    np.testing.assert_array_equal(silhouette_costs(m, s), [0.0, 1.0])
    np.testing.assert_array_equal(silhouette_costs(m, s, (0.3, 2.0)), [0.0, 2.3])


def test_empty_mask_conventions() -> None:
    s = np.zeros((5, 5), bool)
    s[2, 2] = True
    empty = np.zeros((1, 5, 5), bool)
    # Empty model: term1 = 1 (as bad as disjoint), term2 = 1 (nothing covered).
    np.testing.assert_array_equal(silhouette_costs(empty, s), [1.0])
    # Empty silhouette: term2 = 0; every model, visible or not, costs exactly w_m2i.
    m = np.zeros((3, 5, 5), bool)
    m[1, 0, 0] = True
    m[2] = True
    np.testing.assert_array_equal(
        silhouette_costs(m, np.zeros((5, 5), bool), (0.3, 0.7)), [0.3] * 3
    )


def test_input_errors_name_the_argument() -> None:
    m = np.zeros((2, 4, 4), bool)
    s = np.zeros((4, 4), bool)
    with pytest.raises(ValueError, match="model_masks"):
        silhouette_costs(m.astype(np.uint8), s)
    with pytest.raises(ValueError, match="model_masks"):
        silhouette_costs(m[0], s)
    with pytest.raises(ValueError, match="silhouette"):
        silhouette_costs(m, s.astype(float))
    with pytest.raises(ValueError, match="silhouette"):
        silhouette_costs(m, np.zeros((4, 5), bool))
    with pytest.raises(ValueError, match="weights"):
        silhouette_costs(m, s, (0.5, -1.0))
    with pytest.raises(ValueError, match="weights"):
        silhouette_costs(m, s, (0.5,))


def test_non_contiguous_inputs() -> None:
    rng = np.random.default_rng(4)
    m = rng.random((6, 20, 24)) < 0.5
    s = rng.random((20, 24)) < 0.5
    got = silhouette_costs(m[:, ::2, ::2], s[::2, ::2])
    np.testing.assert_allclose(got, _reference_costs(m[:, ::2, ::2], s[::2, ::2]))


# --- real rasterised masks ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def scene():
    shape = BodyShape()
    cameras = humaneva_like_rig()
    truth = np.zeros(N_DOF)
    truth[dof_index("root_tz")] = 950.0
    silhouettes = {c.name: render_masks(truth, shape, c, 4)[0] for c in cameras}
    return shape, cameras, truth, silhouettes


def test_true_state_scores_lowest(scene) -> None:
    shape, cameras, truth, silhouettes = scene
    states = [truth.copy()]
    for name, delta in [
        ("root_tx", 100.0),
        ("root_ty", -100.0),
        ("root_tz", 100.0),
        ("root_yaw", np.deg2rad(90.0)),
        ("root_pitch", np.deg2rad(30.0)),
        ("hip_l_flexion", np.deg2rad(60.0)),
        ("shoulder_r_abduction", np.deg2rad(80.0)),
    ]:
        x = truth.copy()
        x[dof_index(name)] += delta
        states.append(x)
    costs = view_costs(np.array(states), shape, cameras, silhouettes, scale=4)
    assert costs.shape == (len(states), 4)
    np.testing.assert_array_equal(costs[0], 0.0)
    fused = fuse_equal(costs)
    assert np.all(fused[1:] > fused[0] + 0.01), fused
    # The same with the list form and full-resolution silhouettes down-sampled inside.
    full = [render_masks(truth, shape, c, 1)[0] for c in cameras]
    costs_full = view_costs(np.array(states), shape, cameras, full, scale=4)
    assert np.all(fuse_equal(costs_full)[1:] > fuse_equal(costs_full)[0])


def test_view_costs_errors_name_camera(scene) -> None:
    shape, cameras, truth, silhouettes = scene
    with pytest.raises(ValueError, match="C3"):
        view_costs(truth, shape, cameras, {k: v for k, v in silhouettes.items() if k != "C3"})
    bad = dict(silhouettes, C2=np.zeros((10, 10), bool))
    with pytest.raises(ValueError, match="C2"):
        view_costs(truth, shape, cameras, bad)
    with pytest.raises(ValueError, match="silhouettes"):
        view_costs(truth, shape, cameras, list(silhouettes.values())[:3])


def _majority(count: int, area: int) -> bool:
    """The documented rule: a pixel is set when at least half of its block is."""
    return 2 * count >= area


def _reference_downsample(mask: np.ndarray, scale: int, rule=_majority) -> np.ndarray:
    """Loop-per-block NumPy reference of block down-sampling: output pixel (r, c) applies
    ``rule(set pixels, scale**2)`` to the full block ``[scale r, scale r + scale) x [scale c,
    scale c + scale)``; the ragged last rows and columns (no full block) are dropped."""
    h, w = mask.shape[0] // scale, mask.shape[1] // scale
    out = np.zeros((h, w), dtype=bool)
    for r in range(h):
        for c in range(w):
            block = mask[scale * r : scale * r + scale, scale * c : scale * c + scale]
            out[r, c] = rule(int(np.count_nonzero(block)), scale * scale)
    return out


def _downsample_masks() -> list[np.ndarray]:
    """Random masks of odd sizes (ragged edges) and densities from sparse to full."""
    rng = np.random.default_rng(5)
    return [rng.random((49, 66)) < p for p in (0.1, 0.35, 0.5, 0.65, 0.9)]


def test_block_downsample_matches_a_reference_of_its_rule() -> None:
    for mask in _downsample_masks():
        np.testing.assert_array_equal(_block_downsample(mask, 1), mask)
        for scale in (2, 4):
            expected = _reference_downsample(mask, scale)
            assert expected.shape == (49 // scale, 66 // scale)
            np.testing.assert_array_equal(_block_downsample(mask, scale), expected)
            # The kernels' Python bodies give the same.
            kernel = {2: render_kernels._downsample_2, 4: render_kernels._downsample_4}[scale]
            out = np.empty(expected.shape, np.uint8)
            kernel.py_func(mask.view(np.uint8), out)
            np.testing.assert_array_equal(out.view(bool), expected)
    with pytest.raises(ValueError, match="scale"):
        _block_downsample(mask, 3)


def test_block_downsample_by_hand() -> None:
    """2 x 2 blocks with 0, 1, 2, 3 and 4 pixels set; the ragged column and row are dropped."""
    mask = np.zeros((5, 11), dtype=bool)
    mask[0, 2] = True  # 1 of 4: off
    mask[0, 4] = mask[1, 5] = True  # 2 of 4 (a diagonal): on
    mask[0:2, 6:8] = True
    mask[1, 6] = False  # 3 of 4: on
    mask[0:2, 8:10] = True  # 4 of 4: on
    mask[:, 10] = mask[4, :] = True  # the ragged edge: ignored
    np.testing.assert_array_equal(
        _block_downsample(mask, 2),
        [[False, False, True, True, True], [False, False, False, False, False]],
    )


@pytest.mark.parametrize(
    "mutant",
    [
        lambda count, area: count > 0,  # any pixel of the block
        lambda count, area: 2 * count > area,  # more than half
        lambda count, area: count == area,  # every pixel
        lambda count, area: 4 * count >= area,  # a quarter
    ],
    ids=["any", "more-than-half", "all", "quarter"],
)
def test_block_downsample_reference_tells_mutated_rules_apart(mutant) -> None:
    """The reference and the masks of the test above catch a wrong rule at either scale."""
    for scale in (2, 4):
        assert any(
            not np.array_equal(_block_downsample(m, scale), _reference_downsample(m, scale, mutant))
            for m in _downsample_masks()
        ), scale


# --- fusion --------------------------------------------------------------------------------------


def test_fuse_equal_is_eq7() -> None:
    rng = np.random.default_rng(6)
    c = rng.random((10, 4, 3))
    np.testing.assert_allclose(fuse_equal(c), c.sum(axis=(1, 2)) / (4 * 3), rtol=1e-14)
    np.testing.assert_allclose(fuse_equal(c[:, :, 0]), c[:, :, 0].mean(axis=1), rtol=1e-14)


def test_equal_theta_reduces_exactly_to_eq7() -> None:
    rng = np.random.default_rng(7)
    for c in (rng.random((15, 4)), rng.random((15, 3, 2))):
        k = c.shape[1]
        np.testing.assert_array_equal(fuse_weighted(c, np.full(k, 1.0 / k)), fuse_equal(c))
        np.testing.assert_array_equal(fuse_weighted(c, view_weights(np.ones(k))), fuse_equal(c))


def test_fuse_weighted_is_eq9() -> None:
    c = np.array([[1.0, 2.0, 4.0], [0.0, 1.0, 0.0]])
    theta = np.array([0.5, 0.25, 0.25])
    np.testing.assert_allclose(fuse_weighted(c, theta), [0.5 + 0.5 + 1.0, 0.25])


def test_view_weights() -> None:
    e = np.array([0.1, 0.4, 0.2, 0.3])
    theta = view_weights(e)
    assert theta.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(theta, e)  # already sums to 1
    assert np.argmax(view_weights([0.2, 0.5, 0.2])) == 1  # larger error, larger weight
    assert np.all(np.diff(view_weights([0.1, 0.2, 0.3, 0.9])) > 0)
    np.testing.assert_array_equal(view_weights(np.zeros(4)), equal_weights(4))
    rng = np.random.default_rng(8)
    for _ in range(20):
        assert view_weights(rng.random(5)).sum() == pytest.approx(1.0, abs=1e-12)


def test_view_weights_tracks_frames() -> None:
    vw = ViewWeights(3)
    c = np.array([[0.2, 0.4, 0.6]])
    np.testing.assert_array_equal(vw.fuse(c), fuse_equal(c))  # first frame: eq. 7
    theta = vw.update([0.1, 0.3, 0.1])
    np.testing.assert_allclose(theta, [0.2, 0.6, 0.2])
    np.testing.assert_allclose(vw.fuse(c), [0.2 * 0.2 + 0.6 * 0.4 + 0.2 * 0.6])
    vw.reset()
    np.testing.assert_array_equal(vw.theta, equal_weights(3))
    with pytest.raises(ValueError, match="estimate_costs"):
        vw.update([0.1, 0.2])


def test_fusion_errors_name_the_argument() -> None:
    with pytest.raises(ValueError, match="costs"):
        fuse_equal(np.zeros(4))
    with pytest.raises(ValueError, match="costs"):
        fuse_equal(np.zeros((3, 0)))
    with pytest.raises(ValueError, match="theta"):
        fuse_weighted(np.zeros((3, 4)), np.full(3, 1 / 3))
    with pytest.raises(ValueError, match="theta"):
        fuse_weighted(np.zeros((3, 2)), np.array([0.7, 0.7]))
    with pytest.raises(ValueError, match="theta"):
        fuse_weighted(np.zeros((3, 2)), np.array([1.5, -0.5]))
    with pytest.raises(ValueError, match="estimate_costs"):
        view_weights(np.array([0.1, -0.2]))
    with pytest.raises(ValueError, match="estimate_costs"):
        view_weights(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="estimate_costs"):
        view_weights(np.array([0.1, np.nan]))
    with pytest.raises(ValueError, match="n_views"):
        ViewWeights(0)
