"""Localized level set on pixel lists (``_levelset_sparse``) against the row-span kernels.

The tolerance is zero: the masks, phi and iteration counts of ``method="lists"`` equal those of
``method="spans"`` (the earlier implementation) bit for bit, on the noisy ellipse and on studio
frames, with the window sums kept up to date (integer feature) or rebuilt (float feature). The
new kernels are checked against their py_func and NumPy references.
"""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import cv2
import numpy as np
import pytest
from levelset_helpers import LONG, ellipse_scene
from scipy import ndimage as ndi

from humantrack.camera import humaneva_like_rig
from humantrack.io.sequence import Sequence
from humantrack.pipeline.stages import sequence_backgrounds
from humantrack.render.studio import synthesize_clip
from humantrack.silhouette import _levelset_kernels as _k
from humantrack.silhouette import _levelset_sparse as _s
from humantrack.silhouette import _levelset_sparse_state as _st
from humantrack.silhouette.background import foreground
from humantrack.silhouette.chain import level_set_feature
from humantrack.silhouette.cleanup import cleanup
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.levelset import (
    PATIENCE,
    _kernel_arguments,
    _sparse_arguments,
    _window,
    reach,
    refine,
)
from humantrack.silhouette.shadow import hsv_of, shadow_mask_hsv

FAR = float(reach(1.2))


def assert_same_refine(feature, initial, config):
    """refine with pixel lists equals refine with row spans, bit for bit."""
    spans = refine(feature, initial, config, method="spans")
    lists = refine(feature, initial, config, method="lists")
    np.testing.assert_array_equal(lists.mask, spans.mask)
    np.testing.assert_array_equal(lists.phi, spans.phi)
    assert lists.iterations == spans.iterations
    return lists


def roi_case(feature, initial, config):
    """The ROI feature, mask and active box that refine hands its kernels."""
    (r0, r1, c0, c1), active = _window(initial, config.margin, config.radius)
    feat = np.ascontiguousarray(feature[r0:r1, c0:c1], dtype=np.float64)
    return feat, np.array(initial[r0:r1, c0:c1], order="C"), active


# --- small kernels ------------------------------------------------------------------------


@pytest.mark.parametrize("fn", [_st.integer_valued, _st.integer_valued.py_func])
def test_integer_valued_matches_numpy(fn):
    rng = np.random.default_rng(3)
    grey = rng.integers(0, 256, (30, 40)).astype(np.float64)
    assert fn(grey) and fn(-grey)
    noisy = grey + 0.25
    assert not fn(noisy)
    assert fn(grey) == bool(np.array_equal(grey, np.round(grey)))
    assert not fn(np.full((4, 4), 2.0**50))  # the sum of magnitudes reaches 2^53
    assert fn(np.zeros((0, 3)))


@pytest.mark.parametrize("fn", [_st._window_tables, _st._window_tables.py_func])
def test_window_tables_equal_brute_force_window_sums(fn):
    rng = np.random.default_rng(5)
    h, w, rad = 17, 23, 4
    feature = rng.integers(0, 256, (h, w)).astype(np.float64)
    inside = rng.random((h, w)) < 0.4
    count_in = np.empty((h + 1, w + 1))
    sum_in = np.empty((h + 1, w + 1))
    _k._integrals(inside, feature, count_in, sum_in)
    sum_all = cv2.integral(feature, sdepth=cv2.CV_64F)
    active = np.array([2, h - 1, 3, w], dtype=np.int64)
    tables = [np.full((h, w), -1.0) for _ in range(4)]
    fn(count_in, sum_in, sum_all, rad, active, *tables)
    for t in tables:  # only the active box is written
        assert (t[:2] == -1).all() and (t[h - 1 :] == -1).all() and (t[:, :3] == -1).all()
    for r in range(2, h - 1):
        for c in range(3, w):
            win = (slice(max(r - rad, 0), r + rad + 1), slice(max(c - rad, 0), c + rad + 1))
            assert tables[0][r, c] == inside[win].sum()
            assert tables[1][r, c] == (feature * inside)[win].sum()
            assert tables[2][r, c] == feature[win].sum()
            assert tables[3][r, c] == inside[win].size


@pytest.mark.parametrize("use_py_func", [False, True])
def test_start_equals_the_redistance_of_the_mask_and_lists_its_pixels(use_py_func):
    """phi of _start equals Redistance of +-1/2 bit for bit; front, near and band lists hold
    exactly the pixels their definitions name."""
    image, truth = ellipse_scene()
    initial = np.roll(truth, (3, -3), axis=(0, 1))
    grey = np.round(255 * image)
    feat, inside, active = roi_case(grey, initial, LONG)
    want = np.empty(feat.shape)
    rd = _k.Redistance(feat.shape, int(FAR))
    rd(np.where(inside, -0.5, 0.5), want)
    if use_py_func:
        original = _st._start
        _st._start = original.py_func
    try:
        state = _st.SparseState(inside.copy(), feat, LONG.radius, LONG.band, active, FAR)
    finally:
        if use_py_func:
            _st._start = original
    np.testing.assert_array_equal(state.phi, want)
    np.testing.assert_array_equal(state.stepped, want)
    assert state.incremental
    n_front, n_near, n_band, _ = state.counts

    def pixels(rc, n):
        return {tuple(p) for p in rc[:n]}

    front = set(zip(*np.nonzero(rd.is_front), strict=True))
    assert pixels(state.front, n_front) == front
    assert len(front) == n_front
    near = front | set(zip(*np.nonzero(np.abs(want) != FAR), strict=True))
    assert pixels(state.near, n_near) == near and len(near) == n_near
    box = np.zeros(feat.shape, dtype=bool)
    box[active[0] : active[1], active[2] : active[3]] = True
    band = set(zip(*np.nonzero(box & (np.abs(want) <= LONG.band)), strict=True))
    assert pixels(state.band_px, n_band) == band and len(band) == n_band
    codes = np.where(rd.is_front != 0, _s.FRONT, np.where(inside, _s.INSIDE, _s.OUTSIDE))
    np.testing.assert_array_equal(state.side, codes)
    assert np.isinf(state.dist2).all()


# --- the iteration ------------------------------------------------------------------------


@pytest.mark.parametrize("integer", [True, False])
@pytest.mark.parametrize("energy", ["chan_vese", "mean_separation"])
def test_sparse_iterate_equals_the_row_span_iteration_step_by_step(integer, energy):
    """Every iteration leaves the same phi and mask as _k._iterate, bit for bit."""
    image, truth = ellipse_scene()
    feature = np.round(255 * image) if integer else image
    initial = ndi.binary_erosion(truth, iterations=3)
    config = replace(LONG, energy=energy)
    feat, inside, active = roi_case(feature, initial, config)
    spans = _kernel_arguments(feat, inside.copy(), config, active, FAR)
    lists = _sparse_arguments(feat, inside.copy(), config, active, FAR)
    assert lists[-1] is integer  # window sums kept up to date for the integer feature only
    still_a = still_b = 0
    for _ in range(25):
        _, still_a = _k._iterate(*spans, 1, PATIENCE, still_a)
        _, still_b = _s._sparse_iterate(*lists, 1, PATIENCE, still_b)
        np.testing.assert_array_equal(lists[0], spans[0])
        np.testing.assert_array_equal(lists[1], spans[0])  # stepped = phi between iterations
        np.testing.assert_array_equal(lists[2], spans[1])
        assert still_a == still_b


def test_sparse_iterate_matches_py_func():
    image, truth = ellipse_scene()
    initial = np.roll(truth, (2, -2), axis=(0, 1))
    feat, inside, active = roi_case(np.round(255 * image), initial, LONG)
    results = []
    for fn in (_s._sparse_iterate, _s._sparse_iterate.py_func):
        args = _sparse_arguments(feat, inside.copy(), LONG, active, FAR)
        done = fn(*args, 3, PATIENCE, 0)
        counts = args[21]
        assert counts.shape == (4,) and counts[_s.N_FRONT] > 0
        results.append((args[0], args[2], done, counts, args[14][: counts[_s.N_FRONT]]))
    for a, b in zip(*results, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("energy", ["chan_vese", "mean_separation"])
@pytest.mark.parametrize("start", ["shrunk4", "grown4", "shifted3", "corner"])
@pytest.mark.parametrize("integer", [True, False])
def test_refine_with_lists_equals_refine_with_spans(energy, start, integer):
    image, truth = ellipse_scene()
    if start == "corner":
        image, truth = image[22:, 25:], truth[22:, 25:]  # cut by the top and left borders
    initial = {
        "shrunk4": lambda m: ndi.binary_erosion(m, iterations=4),
        "grown4": lambda m: ndi.binary_dilation(m, iterations=4),
        "shifted3": lambda m: np.roll(m, (3, -3), axis=(0, 1)),
        "corner": lambda m: ndi.binary_dilation(m, iterations=2),
    }[start](truth)
    feature = np.round(255 * image) if integer else image
    assert_same_refine(feature, initial, replace(LONG, energy=energy, margin=5))


@pytest.mark.parametrize("band", [1.0, 2.0, 3.5])
def test_lists_equal_spans_for_other_bands(band):
    """Other band widths: other truncations and spreading windows (the general loops)."""
    image, truth = ellipse_scene()
    initial = ndi.binary_erosion(truth, iterations=3)
    assert_same_refine(np.round(255 * image), initial, replace(LONG, band=band, margin=5))
    assert_same_refine(image, initial, replace(LONG, band=band, margin=5))


def test_callback_sees_the_same_masks_with_both_methods():
    image, truth = ellipse_scene()
    initial = np.roll(truth, (3, -3), axis=(0, 1))
    seen = {"spans": [], "lists": []}
    for method, masks in seen.items():
        refine(image, initial, LONG, lambda i, m, masks=masks: masks.append(m), method=method)
    assert len(seen["lists"]) == len(seen["spans"]) > 0
    for a, b in zip(seen["lists"], seen["spans"], strict=True):
        np.testing.assert_array_equal(a, b)


def test_unknown_method_is_named():
    image, truth = ellipse_scene()
    with pytest.raises(Exception, match="method"):
        refine(image, truth, LONG, method="dense")


# --- studio frames ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def studio_frames(tmp_path_factory):
    """Level-set inputs of two walk frames filmed by one camera of the default rig at half
    size: (feature, start) pairs for the grey and the difference features."""
    cams = [
        dataclasses.replace(c, size=(c.width, c.height - 1))
        for c in (cam.scaled(2) for cam in humaneva_like_rig()[:1])
    ]
    root = tmp_path_factory.mktemp("studio")
    seq = Sequence(synthesize_clip("walk", root, cameras=cams, max_frames=2))
    config = SilhouetteConfig()
    (cam,) = seq.camera_names
    bg = sequence_backgrounds(seq, config)[cam]
    cases = []
    for frame in seq.frames():
        image = frame.images[cam]
        fg = foreground(image, bg.model, config.background.log10_delta_improved)
        shadow = shadow_mask_hsv(hsv_of(image), bg.mean_hsv, fg, config.shadow)
        start = cleanup(fg & ~shadow, config.cleanup)
        for kind in ("grey", "difference"):
            cases.append((kind, level_set_feature(image, bg, kind), start))
    return config, cases


def test_lists_equal_spans_on_studio_frames(studio_frames):
    """Zero pixels differ (the stated tolerance) on studio frames, grey (window sums kept up
    to date) and background-difference (rebuilt) features alike."""
    config, cases = studio_frames
    kinds = set()
    for kind, feature, start in cases:
        assert start.sum() > 500  # the person is there
        result = assert_same_refine(feature, start, config.levelset)
        assert result.iterations > 0
        kinds.add((kind, _st.integer_valued(np.asarray(feature, dtype=np.float64))))
    assert kinds == {("grey", True), ("difference", False)}
