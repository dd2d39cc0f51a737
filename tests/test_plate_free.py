"""The plate-free background: kernels vs py_func and NumPy, a still person, exposure, studio F."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from humantrack.errors import InputError
from humantrack.silhouette import _plate_free_kernels as K
from humantrack.silhouette.background import median_background
from humantrack.silhouette.chain import ViewBackground, baseline_silhouette, improved_silhouette
from humantrack.silhouette.config import BackgroundConfig, SilhouetteConfig
from humantrack.silhouette.exposure import apply_gains, exposure_gains
from humantrack.silhouette.plate_free import (
    LIT_SUPPORT,
    background_without_plates,
    gather_frames,
    masked_median,
    plate_free_background,
    sample_indices,
)

# ---------------------------------------------------------------------------------------------
# NumPy references, written without the kernels' helpers
# ---------------------------------------------------------------------------------------------


def lit_reference(values: np.ndarray, epsilon: float, support: float) -> np.ndarray:
    """Rows of ``values`` (n, 3) not darker than epsilon x the brightness max(2, ceil(support
    n)) of them reach."""
    n = len(values)
    if n == 0 or epsilon <= 0:
        return values
    v = values.max(axis=1)
    need = min(max(2, math.ceil(support * n)), n)
    return values[v >= epsilon * np.sort(v)[n - need]]


def masked_median_reference(stack, keep, epsilon, support=LIT_SUPPORT):
    _, h, w, _ = stack.shape
    med = np.full((h, w, 3), np.nan)
    mad = np.full((h, w, 3), np.nan)
    for r in range(h):
        for c in range(w):
            vals = stack[keep[:, r, c], r, c].astype(np.float64)
            if len(vals):
                vals = lit_reference(vals, epsilon, support)
                med[r, c] = np.median(vals, axis=0)
                mad[r, c] = np.median(np.abs(vals - med[r, c]), axis=0)
    return med, mad, keep.sum(axis=0)


def ray_refs_reference(r, c, certain, colours, start):
    """Per ray (16, equally spaced), the colours of its first 4 certain pixels."""
    h, w = certain.shape
    rays = []
    for a in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
        refs, s = [], start
        while len(refs) < 4:
            rr = int(np.floor(r + s * math.sin(a) + 0.5))
            cc = int(np.floor(c + s * math.cos(a) + 0.5))
            if not (0 <= rr < h and 0 <= cc < w):
                break
            if certain[rr, cc] and (rr, cc) != (r, c):
                refs.append(colours[rr, cc])
            s += 1.0
        if refs:
            rays.append(np.array(refs))
    return rays


def nearest(value, rays):
    """Median over rays of the smallest largest-channel difference to the ray's colours."""
    if not rays:
        return np.inf
    return float(np.median([np.abs(refs - value).max(axis=1).min() for refs in rays]))


def relabel_reference(stack, candidates, certain, medians, tau, epsilon):
    _, h, w, _ = stack.shape
    new = np.full((h, w, 3), np.nan)
    passed = np.full((h, w), -1)
    dist = np.full((h, w), np.nan)
    for r, c in zip(*np.nonzero(candidates), strict=True):
        rays = ray_refs_reference(r, c, certain, medians, 1.0)
        dist[r, c] = nearest(medians[r, c], rays)
        ok = np.array([nearest(v, rays) <= tau for v in stack[:, r, c].astype(np.float64)])
        passed[r, c] = ok.sum()
        if ok.any():
            vals = lit_reference(stack[ok, r, c].astype(np.float64), epsilon, LIT_SUPPORT)
            new[r, c] = np.median(vals, axis=0)
    return new, passed, dist


# ---------------------------------------------------------------------------------------------
# Kernels
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("epsilon", [0.0, 0.95])
def test_masked_median_kernel_matches_py_func_and_numpy(rng, epsilon):
    stack = rng.integers(0, 256, (9, 5, 6, 3), dtype=np.uint8)
    stack[:4, 0, 0] = 200  # a lit group of 4 over 5 darker samples
    stack[4:, 0, 0] = 120
    keep = rng.random((9, 5, 6)) < 0.7
    keep[:, 0, 0] = True
    keep[:, 1, 1] = False  # nothing kept: NaN
    want = masked_median_reference(stack, keep, epsilon)
    got = masked_median(stack, keep, epsilon)
    outs = [np.empty((5, 6, 3), np.float32), np.empty((5, 6, 3), np.float32)]
    outs.append(np.empty((5, 6), np.int32))
    K._masked_median.py_func(stack, keep, epsilon, LIT_SUPPORT, *outs)
    for a, b, c in zip(got, outs, want, strict=True):
        np.testing.assert_allclose(a, b, equal_nan=True)
        np.testing.assert_allclose(a, c, equal_nan=True)
    assert np.isnan(got[0][1, 1]).all() and got[2][1, 1] == 0
    assert got[0][0, 0, 0] == (200 if epsilon else 120)


def test_masked_median_keeping_everything_is_the_median_background(rng):
    stack = rng.integers(0, 256, (7, 4, 5, 3), dtype=np.uint8)
    med, mad, counts = masked_median(stack, np.ones((7, 4, 5), bool))
    model = median_background(stack, BackgroundConfig(min_variance=1e-6))
    np.testing.assert_allclose(med, model.means[0])
    np.testing.assert_allclose(np.maximum((1.4826 * mad) ** 2, 1e-6), model.variances[0], 1e-5)
    assert (counts == 7).all()


def test_relabel_kernel_matches_py_func_and_numpy(rng):
    s, h, w = 8, 14, 16
    stack = rng.integers(90, 110, (s, h, w, 3), dtype=np.uint8)
    stack[:5, 5:9, 6:10] = rng.integers(200, 230, (5, 4, 4, 3))  # the "person" in 5 of 8
    stack[5, 9, 5:11] = 60  # a shadow in one of the frames without the person
    medians = np.median(stack, axis=0)
    candidates = np.zeros((h, w), bool)
    candidates[4:10, 5:11] = True
    certain = ~candidates
    args = (stack, candidates, certain, medians, 12.0, 0.95, LIT_SUPPORT)

    def run(fn):
        outs = (np.empty((h, w, 3), np.float32), np.empty((h, w, 3), np.float32))
        outs += (np.empty((h, w), np.int32), np.empty((h, w), np.float64))
        fn(*args, *outs)
        return outs

    fast, slow = run(K._relabel), run(K._relabel.py_func)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a, b, equal_nan=True)
    new, passed, dist = relabel_reference(stack, candidates, certain, medians, 12.0, 0.95)
    np.testing.assert_allclose(fast[0], new, equal_nan=True)
    np.testing.assert_array_equal(fast[2], passed)
    np.testing.assert_allclose(fast[3], dist, equal_nan=True)
    # Inside the person the median is the person (far from every reference) and exactly the
    # 3 frames without them pass.
    assert (dist[5:9, 6:10] > 12).all() and (passed[5:9, 6:10] == 3).all()
    assert (passed[~candidates] == -1).all()


@pytest.mark.parametrize("n_rays", [0, 1, 5, 8, 16])
def test_within_is_the_distance_test(rng, n_rays):
    """``_within`` answers ``_distance <= tau`` for odd and even ray counts, ties included
    (tau set to the middle distances themselves and to their average)."""
    refs = np.empty((K.N_RAYS, K.REFS_PER_RAY, 3))
    counts = np.zeros(K.N_RAYS, np.int64)
    work = np.empty(K.N_RAYS)
    for _ in range(300):
        refs[:] = rng.integers(0, 60, refs.shape)
        counts[:] = 0
        counts[rng.permutation(K.N_RAYS)[:n_rays]] = rng.integers(1, K.REFS_PER_RAY + 1, n_rays)
        value = rng.integers(0, 60, 3).astype(np.float64)
        dists = sorted(
            np.abs(refs[d, : counts[d]] - value).max(axis=1).min()
            for d in range(K.N_RAYS)
            if counts[d]
        )
        want_distance = float(np.median(dists)) if dists else np.inf
        assert K._distance(value, refs, counts, work) == want_distance
        taus = [float(rng.uniform(0, 60)), want_distance if dists else 10.0]
        if len(dists) >= 2 and len(dists) % 2 == 0:
            h = len(dists) // 2
            taus += [dists[h - 1], dists[h], 0.5 * (dists[h - 1] + dists[h]) - 1e-9]
        for tau in taus:
            want = want_distance <= tau
            assert K._within(value, refs, counts, tau, work) == want
            assert K._within.py_func(value, refs, counts, tau, work) == want


def test_relabel_kernel_with_repeated_frames_and_many_candidates(rng):
    """Frames that repeat the one before (the kernel reuses their test) and more candidates
    than one block of the parallel loop: the kernel, its py_func and NumPy agree."""
    s, h, w = 6, 40, 30
    base = rng.integers(95, 106, (s, h, w, 3), dtype=np.uint8)
    base[:4, 8:30, 6:24] = rng.integers(180, 240, (4, 22, 18, 3))  # the "person"
    base[1] = base[0]  # a repeated frame, person included
    base[5, 10:20] = base[4, 10:20]  # repeated in part
    medians = np.median(base, axis=0)
    candidates = np.zeros((h, w), bool)
    candidates[6:32, 4:26] = True  # 572 candidates: three blocks of 256
    certain = ~candidates
    args = (base, candidates, certain, medians, 15.0, 0.95, LIT_SUPPORT)

    def run(fn):
        outs = (np.empty((h, w, 3), np.float32), np.empty((h, w, 3), np.float32))
        outs += (np.empty((h, w), np.int32), np.empty((h, w), np.float64))
        fn(*args, *outs)
        return outs

    fast, slow = run(K._relabel), run(K._relabel.py_func)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a, b)
    new, passed, dist = relabel_reference(base, candidates, certain, medians, 15.0, 0.95)
    np.testing.assert_allclose(fast[0], new, equal_nan=True)
    np.testing.assert_array_equal(fast[2], passed)
    np.testing.assert_allclose(fast[3], dist, equal_nan=True)
    assert (passed[10:30, 8:22] == 2).all()  # only the 2 frames without the person pass


@pytest.mark.parametrize("size", [(9, 11), (40, 23)])
def test_table_references_are_the_rays_from_one_pixel_out(rng, size):
    """The offset table gives every pixel the references ``_ray_references`` finds from
    1 pixel out, and the NumPy walk of the rays (kernel and py_func)."""
    h, w = size
    certain = rng.random((h, w)) < 0.3
    colours = rng.uniform(0, 255, (h, w, 3))
    table = K._ray_table(h, w)
    np.testing.assert_array_equal(table, K._ray_table.py_func(h, w))
    shape = (K.N_RAYS, K.REFS_PER_RAY, 3)
    for r in range(h):
        for c in range(w):
            a, ca = np.full(shape, np.nan), np.zeros(K.N_RAYS, np.int64)
            b, cb = np.full(shape, np.nan), np.zeros(K.N_RAYS, np.int64)
            K._ray_references(r, c, certain, colours, 1.0, a, ca)
            K._table_references(r, c, certain, colours, table, b, cb)
            np.testing.assert_array_equal(ca, cb)
            for d in range(K.N_RAYS):
                np.testing.assert_array_equal(a[d, : ca[d]], b[d, : cb[d]])
            rays = ray_refs_reference(r, c, certain, colours, 1.0)
            assert [len(x) for x in rays] == [n for n in cb if n]
            np.testing.assert_array_equal(
                np.concatenate(rays or [np.empty((0, 3))]),
                np.concatenate([b[d, : cb[d]] for d in range(K.N_RAYS)]),
            )
    b, cb = np.empty(shape), np.empty(K.N_RAYS, np.int64)
    K._table_references.py_func(3, 4, certain, colours, table, b, cb)
    K._ray_references(3, 4, certain, colours, 1.0, a, ca)
    np.testing.assert_array_equal(ca, cb)


def test_reference_distances_kernel_matches_py_func(rng):
    stack = rng.integers(0, 256, (4, 9, 11, 3), dtype=np.uint8)
    certain = rng.random((9, 11)) < 0.8
    colours = np.median(stack, axis=0)
    measured = certain & (rng.random((9, 11)) < 0.7)
    fast, slow = np.empty((9, 11)), np.empty((9, 11))
    K._reference_distances(stack, measured, certain, colours, 2.0, 3, fast)
    K._reference_distances.py_func(stack, measured, certain, colours, 2.0, 3, slow)
    np.testing.assert_allclose(fast, slow, equal_nan=True)
    assert np.isnan(fast[~measured]).all()
    r, c = next((r, c) for r, c in zip(*np.nonzero(measured), strict=True) if (r * 11 + c) % 3 == 0)
    refs = ray_refs_reference(r, c, certain, colours, 2.0)
    assert fast[r, c] == pytest.approx(nearest(stack[(r + c) % 4, r, c].astype(float), refs))


# ---------------------------------------------------------------------------------------------
# A still person on a synthetic scene
# ---------------------------------------------------------------------------------------------

H, W, S = 64, 96, 24
STILL = (slice(18, 50), slice(30, 46))  # where the person stands in most frames
AWAY = (slice(18, 50), slice(44, 60))  # where they step to, overlapping STILL by 2 columns
NEVER = (slice(18, 50), slice(44, 46))  # covered in every frame
UNCOVERED = (slice(18, 50), slice(30, 44))  # STILL without the overlap: seen in the away frames


def scene(rng, away=range(16, 20), gain_from=None, gain=1.0):
    """A static background (a wall over a floor, gentle shading, a door edge and a fixed fine
    texture), a person-coloured rectangle at STILL except in the ``away`` frames (then at AWAY),
    Gaussian noise of sigma 2; frames from ``gain_from`` on multiplied by ``gain``."""
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    wall = np.stack([150 + 0.2 * xx, 145 + 0.1 * yy, 130 + 0 * xx], axis=-1)
    floor = np.stack([110 + 0.3 * yy, 100 + 0 * xx, 90 + 0.1 * xx], axis=-1)
    background = np.where((yy < 40)[..., None], wall, floor)
    background[:, 70:] -= 25.0  # a door
    background += rng.uniform(-3.0, 3.0, (H, W, 1))  # fixed texture, the same in every frame
    frames, truth = [], []
    for t in range(S):
        img = background.copy()
        mask = np.zeros((H, W), bool)
        mask[AWAY if t in away else STILL] = True
        img[mask] = (200, 40, 30)
        img = img + rng.normal(0.0, 2.0, img.shape)
        if gain_from is not None and t >= gain_from:
            img = img * gain
        frames.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
        truth.append(mask)
    return np.stack(frames), np.stack(truth), background


def test_still_person_is_left_out_and_the_never_uncovered_pixels_are_unknown(rng):
    frames, truth, background = scene(rng)
    config = SilhouetteConfig()
    plain = median_background(frames, config.background)
    # The plain median is the person where they stand most of the time.
    assert np.abs(plain.means[0][UNCOVERED] - (200, 40, 30)).max() < 8
    got = plate_free_background(frames, config)
    err = np.abs(got.model.means[0] - background).max(axis=2)
    known = ~got.unknown
    assert got.model.source == "masked median" and got.frames == S
    assert err[UNCOVERED].max() < 10 and err[known].max() < 10
    assert got.unknown[NEVER].all()  # the person never uncovers it: reported, not guessed
    assert got.unknown[UNCOVERED].mean() < 0.01  # a pixel or two with no sample passing
    assert got.unknown.sum() < 1.5 * truth.all(axis=0).sum()
    assert got.relabelled[UNCOVERED].mean() > 0.99
    # The improved chain on that background finds the still person whole (unknown aside).
    view = got.view()
    sil = improved_silhouette(frames[3], view, config).silhouette
    assert sil[UNCOVERED].mean() > 0.95 and (sil & ~truth[3] & known).sum() < 20


def plate_free_reference(frames, config):
    """Steps 1-4 of ``plate_free_background`` written the plain way, frame by frame: the first
    median over the whole frames, ``exposure_gains`` per frame, ``foreground`` per frame and
    round against the whole model."""
    from humantrack.silhouette.background import foreground
    from humantrack.silhouette.cleanup import cleanup
    from humantrack.silhouette.plate_free import _grown, _model, _relabel

    bc, floor = config.background, config.background.min_variance
    stack, everything = frames, np.ones(frames.shape[:3], bool)
    medians, mads, _ = masked_median(stack, everything)
    sigma = np.maximum(1.4826 * mads, np.sqrt(floor))
    gains = np.array([exposure_gains(f, medians, sigma) for f in stack])
    stack = np.stack([apply_gains(f, g) for f, g in zip(stack, gains, strict=True)])
    medians, mads, _ = masked_median(stack, everything)
    model = _model(medians, mads, floor)
    delta = bc.log10_delta_improved
    touched = np.zeros(stack.shape[1:3], bool)
    for f in stack:
        touched |= cleanup(foreground(f, model, delta), config.cleanup)
    margin, epsilon = bc.plate_free_margin, config.shadow.epsilon
    medians, new_mads, relabelled, unknown, tau = _relabel(stack, medians, touched, margin, epsilon)
    mads = np.where(np.isnan(new_mads), mads, new_mads)
    never = np.zeros_like(unknown)
    for _ in range(bc.plate_free_rounds):
        current = _model(medians, mads, floor)
        keep = np.stack(
            [~_grown(cleanup(foreground(f, current, delta), config.cleanup), margin) for f in stack]
        )
        new, new_mads, counts = masked_median(stack, keep)
        never = counts == 0
        medians = np.where(never[..., None], medians, new)
        mads = np.where(never[..., None], mads, new_mads)
    return _model(medians, mads, floor), unknown | never, gains, relabelled


@pytest.mark.parametrize("rounds", [1, 2])
def test_the_shortcuts_give_the_plain_computation_bit_for_bit(rng, rounds):
    """The first median on the gains' grid only, the gains of all frames in one call, one
    foreground launch per pass and the rounds' foregrounds recomputed only where the model
    changed: the same background, unknown mask, gains and relabelled pixels as the plain
    computation, exactly (a brighter stretch of frames makes the gains matter)."""
    frames, _, _ = scene(rng, gain_from=18, gain=1.08)
    bc = dataclasses.replace(BackgroundConfig(), plate_free_rounds=rounds)
    config = dataclasses.replace(SilhouetteConfig(), background=bc)
    got = plate_free_background(frames, config)
    model, unknown, gains, relabelled = plate_free_reference(frames, config)
    assert relabelled.any() and (np.ptp(gains, axis=0) > 0.05).all()
    np.testing.assert_array_equal(got.model.means, model.means)
    np.testing.assert_array_equal(got.model.variances, model.variances)
    np.testing.assert_array_equal(got.unknown, unknown)
    np.testing.assert_array_equal(got.gains, gains)
    np.testing.assert_array_equal(got.relabelled, relabelled)


def test_frame_gains_are_exposure_gains_frame_by_frame(rng):
    from humantrack.silhouette.exposure import frame_gains, measuring_grid

    frames, _, background = scene(rng, gain_from=10, gain=0.9)
    mean = background.astype(np.float32)
    sigma = np.full_like(mean, 2.5)
    want = np.array([exposure_gains(f, mean, sigma) for f in frames])
    got = frame_gains(frames, measuring_grid(mean), measuring_grid(sigma))
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(
        frame_gains(frames, measuring_grid(mean)), [exposure_gains(f, mean) for f in frames]
    )
    with pytest.raises(InputError):
        frame_gains(frames, mean, sigma)  # the full-size mean is not the grid


def test_explained_masks_replace_the_chain_in_the_leave_out(rng):
    frames, truth, background = scene(rng)
    got = plate_free_background(frames, SilhouetteConfig(), explained=truth)
    # Unknown: within the margin (2) of the person in every frame, and the pixel or two the
    # relabelling found no background for.
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    always = np.logical_and.reduce([cv2.dilate(m.view(np.uint8), disk) > 0 for m in truth])
    assert (got.unknown >= always).all() and (got.unknown & ~always).sum() <= 4
    assert got.unknown[NEVER].all() and got.unknown[UNCOVERED][:, :-2].mean() < 0.01
    assert np.abs(got.model.means[0] - background).max(axis=2)[~got.unknown].max() < 10
    with pytest.raises(InputError, match=r"explained: expected a bool array of shape"):
        plate_free_background(frames, SilhouetteConfig(), explained=truth[:3])
    zero = SilhouetteConfig(background=BackgroundConfig(plate_free_rounds=0))
    with pytest.raises(InputError, match="plate_free_rounds"):
        plate_free_background(frames, zero, explained=truth)


def test_the_temporal_median_switch_keeps_the_old_background(rng):
    frames, _, _ = scene(rng)
    old = SilhouetteConfig(background=BackgroundConfig(without_plates="temporal median"))
    got = background_without_plates(frames, old)
    want = median_background(frames, BackgroundConfig(median_frames=S))
    assert got.model.source == "temporal median" and not got.unknown.any()
    np.testing.assert_array_equal(got.model.means, want.means)
    assert "temporal median of 24 frames" in got.summary()
    with pytest.raises(InputError, match="without_plates"):
        background_without_plates(frames, old, explained=np.zeros(frames.shape[:3], bool))
    bad = SilhouetteConfig(background=BackgroundConfig(without_plates="mode"))
    with pytest.raises(InputError, match="without_plates"):
        background_without_plates(frames, bad)


def test_sample_indices_and_gather():
    cfg = BackgroundConfig(plate_free_frames=5)
    np.testing.assert_array_equal(sample_indices(101, cfg), [0, 25, 50, 75, 100])
    np.testing.assert_array_equal(sample_indices(3, cfg), [0, 1, 2])
    old = dataclasses.replace(cfg, without_plates="temporal median", median_frames=4)
    np.testing.assert_array_equal(sample_indices(10, old), [0, 2, 4, 6])  # as before
    read = []

    def stream():
        for i in range(100):
            read.append(i)
            yield np.full((2, 3, 3), i, np.uint8)

    got = gather_frames(stream(), np.array([1, 4, 7]))
    assert got[:, 0, 0, 0].tolist() == [1, 4, 7] and read == list(range(9))
    with pytest.raises(InputError, match="frames"):
        gather_frames(iter([]), np.array([0]))
    with pytest.raises(InputError, match="frames: expected dtype uint8"):
        plate_free_background(np.zeros((2, 4, 4, 3)), SilhouetteConfig())
    with pytest.raises(InputError, match=r"frames: expected an array \(S, H, W, 3\)"):
        plate_free_background(np.zeros((4, 4, 3), np.uint8), SilhouetteConfig())


# ---------------------------------------------------------------------------------------------
# Exposure
# ---------------------------------------------------------------------------------------------


def test_exposure_gains_recover_a_gain_with_a_person_in_view(rng):
    frames, truth, background = scene(rng, gain_from=10, gain=1.15)
    mean = np.clip(np.rint(background), 0, 255)
    for t in (3, 12):
        g = exposure_gains(frames[t], mean, np.full(mean.shape, 2.0))
        np.testing.assert_allclose(g, 1.15 if t >= 10 else 1.0, atol=0.01)
    back = apply_gains(frames[12], exposure_gains(frames[12], mean))
    assert np.abs(back[~truth[12]].astype(float) - mean[~truth[12]]).mean() < 2.5
    first = frames[0]
    assert apply_gains(first, np.ones(3)) is first  # nothing to do, no copy
    with pytest.raises(InputError, match="gains"):
        apply_gains(frames[0], [1.0, 0.0, 1.0])
    with pytest.raises(InputError, match=r"mean: expected size"):
        exposure_gains(frames[0], mean[:10])


def test_a_gain_step_leaves_no_specks_when_normalised(rng):
    frames, truth, _ = scene(rng, away=range(2, 5), gain_from=12, gain=1.12)
    config = SilhouetteConfig()
    got = plate_free_background(frames, config)
    # Gains are against the first median, which lies between the two exposures.
    ratio = got.gains[12:].mean(axis=0) / got.gains[:12].mean(axis=0)
    np.testing.assert_allclose(ratio, 1.12, atol=0.01)
    assert got.gains[:12].std(axis=0).max() < 0.005 and got.gains[12:].std(axis=0).max() < 0.005
    view = got.view()
    off = SilhouetteConfig(background=BackgroundConfig(normalise_exposure=False))
    for t in (14, 20):
        specks = improved_silhouette(frames[t], view, off).silhouette & ~truth[t]
        clean = improved_silhouette(frames[t], view, config).silhouette & ~truth[t]
        assert specks.mean() > 0.3  # without normalisation the whole frame is "foreground"
        assert clean.mean() < 0.01


@pytest.mark.parametrize("gain", [0.9, 1.1])
def test_a_uniformly_brighter_or_darker_frame_gives_no_specks_against_plates(rng, gain):
    """A background from plates, a frame whose exposure changed by 10 %: the chains bring the
    frame back to the background's exposure before eq. 5, so only the person is found."""
    frames, truth, background = scene(rng)
    plates = [
        np.clip(np.rint(background + rng.normal(0.0, 2.0, background.shape)), 0, 255).astype(
            np.uint8
        )
        for _ in range(8)
    ]
    config = SilhouetteConfig()
    view = ViewBackground.from_plates(plates, config)
    frame = np.clip(np.rint(frames[3] * gain), 0, 255).astype(np.uint8)
    off = SilhouetteConfig(background=BackgroundConfig(normalise_exposure=False))
    # Unnormalised, eq. 5 finds most of the frame (a darker frame then passes as one big
    # shadow, a brighter one stays foreground).
    specks = improved_silhouette(frame, view, off).foreground & ~truth[3]
    assert specks.mean() > 0.3
    imp = improved_silhouette(frame, view, config)
    assert (imp.foreground & ~truth[3]).mean() < 0.02  # the noise's tail, as at gain 1
    assert (imp.silhouette & ~truth[3]).mean() < 0.005 and imp.silhouette[truth[3]].mean() > 0.95
    base = baseline_silhouette(frame, view, config, 0, log10_delta=0.0).foreground
    assert (base & ~truth[3]).mean() < 0.02


# ---------------------------------------------------------------------------------------------
# A rendered studio clip
# ---------------------------------------------------------------------------------------------


def test_plate_free_background_on_a_studio_clip():
    """On the 5-frame studio jog the plate-free background agrees with the plates away from the
    person, and what it does not know is reported: in the log, on the ViewBackground, and in the
    silhouette stage's packet. (Five frames, over which the person moves a few pixels, are too
    few to recover the background behind them: measured 2026-12-16, 29-63 % of the pixels the
    person covers in all five frames came out unknown, the rest relabelled from their
    surroundings; docs/results.md measures the full clips.)"""
    from track_helpers import small_sequence

    from humantrack.io.sequence import Sequence
    from humantrack.jobs.silhouette_scores import evaluate_sequence
    from humantrack.pipeline.runner import FramePacket
    from humantrack.pipeline.stages import SilhouetteStage, sequence_backgrounds

    seq = Sequence(small_sequence())
    config = SilhouetteConfig()
    lines: list[str] = []
    free = sequence_backgrounds(seq, config, lines.append, plates=False)
    plated = sequence_backgrounds(seq, config)
    assert len(lines) == 4
    assert all("plates ignored; masked median of 5 frames" in line for line in lines)
    assert all("unknown" in line for line in lines)
    for cam in seq.camera_names:
        bg, ref = free[cam], plated[cam]
        assert bg.model.source == "masked median" and ref.unknown is None
        truth = [seq.ground_truth_mask(cam, t, "masks") for t in range(seq.n_frames)]
        always = np.logical_and.reduce(truth)
        # Some of what the person covers in every frame is reported unknown (0.29-0.63
        # measured), and the unknown mask stays near the person (under 0.3 % of the image
        # beyond 15 px of them measured).
        assert bg.unknown[always].mean() > 0.1
        near = cv2.dilate(np.logical_or.reduce(truth).view(np.uint8), np.ones((31, 31), np.uint8))
        far = near == 0
        assert (bg.unknown & far).mean() < 0.005
        # Away from the person the background is the plates' within the sensor noise
        # (median 1 and 95th percentile 2-3 levels measured).
        diff = np.abs(bg.mean_rgb.astype(int) - ref.mean_rgb.astype(int)).max(axis=2)
        assert np.median(diff[far]) <= 2 and np.percentile(diff[far], 95) <= 5
    scores = evaluate_sequence(seq.root, config, stages=("improved",), plates=False)
    assert scores.plates is False and set(scores.unknown) == set(seq.camera_names)
    for image_share, person_share in scores.unknown.values():
        assert 0.0 < image_share < 0.2 and 0.0 < person_share <= 1.0
    stage = SilhouetteStage(free, config, seq.camera_names, kinds=("improved",))
    packet = FramePacket(index=0, images=next(iter(seq.frames())).images)
    stage.process(packet)
    np.testing.assert_array_equal(packet.data["silhouettes"]["C1"]["unknown"], free["C1"].unknown)
