"""Small-component removal and hole filling: hand-made masks, a scipy.ndimage reference, and
the kernels against their py_func and OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage

from humantrack.errors import InputError
from humantrack.silhouette._cleanup_kernels import _component_boxes, _keep_large_components
from humantrack.silhouette.cleanup import cleanup, fill_small_holes, remove_small_components
from humantrack.silhouette.config import CleanupConfig

FOUR = ndimage.generate_binary_structure(2, 1)
EIGHT = ndimage.generate_binary_structure(2, 2)

# ---------------------------------------------------------------------------------------------
# _reference: scipy.ndimage labelling
# ---------------------------------------------------------------------------------------------


def remove_reference(mask, min_area, structure):
    labels, n = ndimage.label(mask, structure=structure)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    keep = sizes >= min_area
    keep[0] = False
    return keep[labels]


def fill_reference(mask, max_area):
    labels, n = ndimage.label(~mask, structure=FOUR)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    fill = sizes <= max_area
    fill[border] = False
    fill[0] = False
    return mask | fill[labels]


def parse(rows: list[str]) -> np.ndarray:
    return np.array([[ch == "#" for ch in row] for row in rows])


# ---------------------------------------------------------------------------------------------
# Hand-made masks
# ---------------------------------------------------------------------------------------------


def test_remove_small_components_by_hand():
    mask = parse(
        [
            "#.....####",  # a single pixel (1); a 2 x 4 bar (8)
            "......####",
            ".#.#......",  # two diagonal pairs: 4-connected 1 + 1 + 1 + 1, 8-connected 4
            "..#.#.....",
            "......###.",  # a 3 x 3 block (9) with one extra pixel (10)
            "......###.",
            "......####",
        ]
    )
    out = remove_small_components(mask, 10)
    assert out.dtype == np.bool_
    assert out.sum() == 10 and out[4:7, 6:10].sum() == 10
    out = remove_small_components(mask, 8)
    assert out.sum() == 18  # bar (8) and block (10)
    out8 = remove_small_components(mask, 4, connectivity=8)
    assert out8[2:4].sum() == 4  # the diagonal chain counts as one component of 4
    assert remove_small_components(mask, 4)[2:4].sum() == 0
    np.testing.assert_array_equal(remove_small_components(mask, 0), mask)
    np.testing.assert_array_equal(remove_small_components(mask, 1), mask)


def test_fill_small_holes_by_hand():
    mask = parse(
        [
            "#####.....",  # left block: two 1-px holes at (1, 1) and (1, 3)
            "#.#.#.####",  # right ring: a 2 x 2 hole at rows 2-3, cols 7-8 (the ring itself
            "#####.#..#",  # touches the border; its hole does not)
            "......#..#",
            "......####",
        ]
    )
    one = fill_small_holes(mask, 1)
    assert one.dtype == np.bool_
    assert one[1, 1] and one[1, 3] and not one[2:4, 7:9].any()
    assert one.sum() == mask.sum() + 2
    four = fill_small_holes(mask, 4)
    assert four[2:4, 7:9].all() and four.sum() == mask.sum() + 6
    assert not four[0, 5:].any() and not four[3:, :6].any()  # border background is no hole
    np.testing.assert_array_equal(fill_small_holes(mask, 0), mask)
    np.testing.assert_array_equal(fill_small_holes(mask, 3), one)


def test_hole_sealed_diagonally_is_a_hole():
    # the ring closes only diagonally at (2, 3)-(3, 2); the hole (2, 2) touches the outside
    # pixel (3, 3) only diagonally, so with 4-connected background it is enclosed
    mask = parse(
        [
            "......",
            ".###..",
            ".#.#..",
            ".##...",
            "......",
        ]
    )
    filled = fill_small_holes(mask, 1)
    assert filled[2, 2] and filled.sum() == mask.sum() + 1


def test_cleanup_uses_config():
    mask = parse(
        [
            "#.........",
            "..#####...",
            "..#.#.#...",
            "..#####...",
            "..........",
        ]
    )
    # speck of 1 (dropped at min_area 10); ring of 13 with holes of 1 px at (2, 3) and (2, 5)
    keep_holes = cleanup(mask, CleanupConfig(min_area=10, fill_holes_under=0))
    assert not keep_holes[0, 0] and keep_holes.sum() == 13
    filled = cleanup(mask, CleanupConfig(min_area=10, fill_holes_under=2))  # holes < 2 px
    assert filled.sum() == 15 and filled[2, 3] and filled[2, 5]
    assert cleanup(mask, CleanupConfig(min_area=10, fill_holes_under=1)).sum() == 13


# ---------------------------------------------------------------------------------------------
# Against the reference on random masks
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("density", [0.3, 0.55, 0.75])
def test_random_masks_match_reference(rng, density):
    for _ in range(5):
        mask = rng.random((23, 31)) < density
        for min_area in (2, 5, 12):
            np.testing.assert_array_equal(
                remove_small_components(mask, min_area), remove_reference(mask, min_area, FOUR)
            )
            np.testing.assert_array_equal(
                remove_small_components(mask, min_area, connectivity=8),
                remove_reference(mask, min_area, EIGHT),
            )
        for max_area in (1, 3, 20):
            np.testing.assert_array_equal(
                fill_small_holes(mask, max_area), fill_reference(mask, max_area)
            )


def test_errors():
    mask = np.zeros((3, 4), bool)
    with pytest.raises(InputError, match="'mask': expected dtype bool, got uint8"):
        remove_small_components(mask.astype(np.uint8), 3)
    with pytest.raises(InputError, match=r"'mask': expected a mask of shape \(H, W\)"):
        fill_small_holes(np.zeros((3, 4, 3), bool), 3)
    with pytest.raises(InputError, match="'connectivity': expected 4 or 8"):
        remove_small_components(mask, 3, connectivity=6)
    with pytest.raises(InputError, match="'min_area': expected an integer"):
        remove_small_components(mask, 2.5)
    assert not remove_small_components(mask, 3).any() and fill_small_holes(~mask, 3).all()


# ---------------------------------------------------------------------------------------------
# Kernels against their py_func and against OpenCV
# ---------------------------------------------------------------------------------------------


def cv2_remove(mask, min_area, connectivity):
    """The former implementation: OpenCV's labelling and areas."""
    _, labels, stats, _ = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8), connectivity=connectivity
    )
    keep = stats[:, cv2.CC_STAT_AREA] >= min_area
    keep[0] = False
    return keep[labels]


@pytest.mark.parametrize("eight", [False, True])
def test_keep_large_components_matches_py_func_and_opencv(rng, eight):
    # Speckle on a 120 x 160 image plus a large blob touching two borders.
    mask = rng.random((120, 160)) < 0.2
    mask[60:, 100:] |= rng.random((60, 60)) < 0.9
    for min_area in (2, 10, 40):
        got = []
        for fn in (_keep_large_components, _keep_large_components.py_func):
            out = np.zeros(mask.shape, dtype=bool)
            fn(mask.astype(np.uint8), min_area, eight, np.empty(mask.size, np.int32), out)
            got.append(out)
        np.testing.assert_array_equal(got[0], got[1])
        np.testing.assert_array_equal(got[0], cv2_remove(mask, min_area, 8 if eight else 4))


def test_component_boxes_match_py_func_and_opencv_stats(rng):
    mask = (rng.random((90, 70)) < 0.35).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    for fn in (_component_boxes, _component_boxes.py_func):
        boxes = fn(labels, n)
        x, y, w, h, area = stats[1:].T
        np.testing.assert_array_equal(boxes[1:], np.stack([x, y, x + w, y + h, area], axis=1))
        np.testing.assert_array_equal(boxes[0], [70, 90, 0, 0, 0])
