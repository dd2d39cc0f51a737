"""Localized level set, refine as a whole: recovery of a known blob from several starts, sign
and curvature conventions, region of interest, borders, symmetry, callback and early stop, the
result's fields, and named errors for bad inputs and settings."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from levelset_helpers import ELLIPSE, LONG, N, ellipse_scene, integrals, run_band_update
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

from humantrack.errors import InputError
from humantrack.silhouette import _levelset_kernels as _k
from humantrack.silhouette.config import LevelSetConfig
from humantrack.silhouette.levelset import PATIENCE, LevelSetResult, reach, refine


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
