"""Localized level set, shortcuts that change nothing: the box (region of interest) and the
narrow band equal the whole-image computation bit for bit (``assert_same_as_whole_image``, from
levelset_helpers; test_silhouette_chain imports it from here), and truncating phi further out
does not change the masks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from levelset_helpers import LONG, assert_same_as_whole_image, ellipse_scene
from scipy import ndimage as ndi

from humantrack.silhouette import levelset
from humantrack.silhouette.levelset import refine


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
