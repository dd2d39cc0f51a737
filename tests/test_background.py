"""Background model and eq. 5: kernel vs py_func and a SciPy reference, fits, thresholds, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import logsumexp
from scipy.stats import norm

from humantrack.errors import InputError
from humantrack.silhouette import _background_kernels
from humantrack.silhouette.background import (
    MAD_TO_SIGMA,
    BackgroundModel,
    background_mean_image,
    fit_background,
    foreground,
    foreground_frames,
    log_likelihood,
    log_threshold,
    median_background,
)
from humantrack.silhouette.config import BackgroundConfig

# ---------------------------------------------------------------------------------------------
# _reference: plain NumPy / SciPy, written without the kernel's precomputed terms
# ---------------------------------------------------------------------------------------------


def log_likelihood_reference(image: np.ndarray, means: np.ndarray, variances: np.ndarray):
    """log((1/K) sum_k prod_c N(I_c; mu_kc, var_kc)) with SciPy's normal log-pdf."""
    x = image.astype(np.float64)[None]
    per_channel = norm.logpdf(x, loc=means.astype(np.float64), scale=np.sqrt(variances))
    return logsumexp(per_channel.sum(axis=-1), axis=0) - math.log(means.shape[0])


def fit_reference(plates: np.ndarray, components: int, floor: float):
    """Mean and sample variance (ddof 1) of each np.array_split group, floored."""
    groups = np.array_split(plates.astype(np.float64), components)
    means = np.stack([g.mean(axis=0) for g in groups])
    var = np.stack([g.var(axis=0, ddof=1) if len(g) > 1 else np.zeros(g.shape[1:]) for g in groups])
    return means, np.maximum(var, floor)


def random_model(rng: np.random.Generator, k: int, h: int, w: int) -> BackgroundModel:
    means = rng.uniform(0, 255, (k, h, w, 3)).astype(np.float32)
    variances = rng.uniform(0.5, 300.0, (k, h, w, 3)).astype(np.float32)
    return BackgroundModel(means, variances, "plates")


def near_image(rng: np.random.Generator, model: BackgroundModel) -> np.ndarray:
    """Pixels near a random component's mean (so the log-sum-exp mixes several terms)."""
    k = rng.integers(0, model.n_components, model.size)
    base = np.take_along_axis(model.means, k[None, ..., None], axis=0)[0]
    noise = rng.normal(0.0, 8.0, base.shape)
    return np.clip(np.rint(base + noise), 0, 255).astype(np.uint8)


# ---------------------------------------------------------------------------------------------
# Kernel
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 2, 3])
def test_kernel_matches_py_func(rng, k):
    model = random_model(rng, k, 6, 7)
    image = near_image(rng, model)
    args = (image, model.means, model.precisions, model.log_norms)
    fast = np.empty(model.size, np.float32)
    slow = np.empty(model.size, np.float32)
    _background_kernels._mixture_log_likelihood(*args, fast)
    _background_kernels._mixture_log_likelihood.py_func(*args, slow)
    np.testing.assert_allclose(fast, slow, rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_foreground_frames_kernel_is_foreground_frame_by_frame(rng, k):
    """One launch for a stack gives each frame's ``foreground`` exactly (the float32 rounding
    of the density and the float32 comparison included), and so does its py_func; both
    agree with the SciPy reference density against the threshold away from it."""
    model = random_model(rng, k, 9, 11)
    frames = np.stack([near_image(rng, model) for _ in range(5)])
    frames[4] = rng.integers(0, 256, (9, 11, 3), dtype=np.uint8)
    for log10_delta in (0.0, 30.0, -5.0):
        want = np.stack([foreground(f, model, log10_delta) for f in frames])
        got = foreground_frames(frames, model, log10_delta)
        np.testing.assert_array_equal(got, want)
        slow = np.empty(frames.shape[:3], bool)
        _background_kernels._mixture_foreground_frames.py_func(
            frames,
            model.means,
            model.precisions,
            model.log_norms,
            np.float32(log_threshold(log10_delta)),
            slow,
        )
        np.testing.assert_array_equal(slow, want)
        ref = np.stack([log_likelihood_reference(f, model.means, model.variances) for f in frames])
        clear = np.abs(ref - log_threshold(log10_delta)) > 1e-3
        np.testing.assert_array_equal(got[clear], (ref < log_threshold(log10_delta))[clear])
    # frames of another size than the model's
    with pytest.raises(InputError):
        foreground_frames(frames[:, :5], model, 0.0)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_log_likelihood_matches_reference(rng, k):
    model = random_model(rng, k, 12, 17)
    for image in (near_image(rng, model), rng.integers(0, 256, (12, 17, 3), dtype=np.uint8)):
        got = log_likelihood(image, model)
        assert got.dtype == np.float32 and got.shape == (12, 17)
        want = log_likelihood_reference(image, model.means, model.variances)
        np.testing.assert_allclose(got, want, rtol=2e-6, atol=1e-4)


def test_far_pixels_do_not_underflow():
    # tiny variance, distance 255 in all channels: log p ~ -1e8, finite, matches the reference
    model = BackgroundModel(
        np.zeros((2, 1, 2, 3), np.float32), np.full((2, 1, 2, 3), 1e-3, np.float32), "plates"
    )
    image = np.full((1, 2, 3), 255, np.uint8)
    got = log_likelihood(image, model)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, log_likelihood_reference(image, model.means, model.variances))


def test_identical_components_equal_one_component(rng):
    one = random_model(rng, 1, 5, 6)
    three = BackgroundModel(
        np.repeat(one.means, 3, axis=0), np.repeat(one.variances, 3, axis=0), "plates"
    )
    image = near_image(rng, one)
    np.testing.assert_allclose(log_likelihood(image, three), log_likelihood(image, one), atol=1e-5)


def test_golden_value():
    # hand computation: var 4 in every channel, pixel 2 levels off in R only:
    # log p = -1.5 ln(2 pi 4) - 0.5 (2^2 / 4) = -1.5 ln(8 pi) - 0.5
    model = BackgroundModel(
        np.full((1, 1, 1, 3), 100, np.float32), np.full((1, 1, 1, 3), 4, np.float32), "plates"
    )
    image = np.array([[[102, 100, 100]]], np.uint8)
    assert log_likelihood(image, model)[0, 0] == pytest.approx(-1.5 * math.log(8 * math.pi) - 0.5)


# ---------------------------------------------------------------------------------------------
# Eq. 5
# ---------------------------------------------------------------------------------------------


def test_log_threshold_values():
    assert log_threshold(0.0) == pytest.approx(-3 * math.log(256))
    assert log_threshold(80) == pytest.approx(math.log(1 / (256**3 * 1e80)))


@pytest.mark.parametrize("log10_delta", [0.0, 10.0, 30.0, 60.0, 80.0])
@pytest.mark.parametrize("variance", [9.0, 25.0])
def test_foreground_at_known_mahalanobis_distances(log10_delta, variance):
    # one channel off by d, the others on the mean: log p = -1.5 ln(2 pi v) - d^2 / (2 v), so
    # eq. 5 says foreground iff d^2 > d_star^2 = 2 v (-1.5 ln(2 pi v) - T), T = log threshold.
    t = -3 * math.log(256) - log10_delta * math.log(10)
    d_star = math.sqrt(2 * variance * (-1.5 * math.log(2 * math.pi * variance) - t))
    below, above = math.floor(d_star), math.ceil(d_star)
    assert 1 <= below < above <= 127 and min(d_star - below, above - d_star) > 1e-3
    model = BackgroundModel(
        np.full((1, 1, 6, 3), 128, np.float32),
        np.full((1, 1, 6, 3), variance, np.float32),
        "plates",
    )
    image = np.full((1, 6, 3), 128, np.uint8)
    image[0, 0, 0] = 128 + below  # R just inside
    image[0, 1, 0] = 128 + above  # R just outside
    image[0, 2, 1] = 128 - below  # G, other sign
    image[0, 3, 1] = 128 - above
    # spread over three channels: (a, a, a) has d^2 = 3 a^2
    a_in, a_out = math.floor(d_star / math.sqrt(3)), math.ceil(d_star / math.sqrt(3))
    image[0, 4] = 128 + a_in
    image[0, 5] = 128 + a_out
    got = foreground(image, model, log10_delta)
    assert got.dtype == np.bool_
    assert got.tolist() == [[False, True, False, True, False, True]]


def test_foreground_between_two_components():
    # components at 50 and 150 (var 100): a pixel at 100 is 5 sigma from both
    means = np.zeros((2, 1, 1, 3), np.float32)
    means[0], means[1] = 50, 150
    model = BackgroundModel(means, np.full((2, 1, 1, 3), 100, np.float32), "plates")
    image = np.full((1, 1, 3), 100, np.uint8)
    # log p = -1.5 ln(200 pi) - 0.5 * 3 * 25 (the two equal terms with weight 1/2 each)
    want = -1.5 * math.log(200 * math.pi) - 37.5
    assert log_likelihood(image, model)[0, 0] == pytest.approx(want, rel=1e-6)
    # log p = -47.16; thresholds: delta 1 -> -16.64, 1e13 -> -46.57, 1e14 -> -48.87
    assert foreground(image, model, 0.0)[0, 0]
    assert foreground(image, model, 13.0)[0, 0]
    assert not foreground(image, model, 14.0)[0, 0]


# ---------------------------------------------------------------------------------------------
# Fitting
# ---------------------------------------------------------------------------------------------


def test_fit_known_mean_and_variance():
    # four plates alternating m - 1, m + 1 (R), m - 3, m + 3 (G), constant (B):
    # mean m; sample variances (4 * 1) / 3, (4 * 9) / 3 = 12, and 0 -> floor
    values = np.array([[99, 47, 7], [101, 53, 7], [99, 47, 7], [101, 53, 7]], np.uint8)
    plates = np.broadcast_to(values[:, None, None, :], (4, 3, 5, 3)).copy()
    model = fit_background(plates, BackgroundConfig(components=1, min_variance=0.5))
    assert model.source == "plates" and model.means.shape == (1, 3, 5, 3)
    assert model.means.dtype == np.float32 and model.variances.dtype == np.float32
    np.testing.assert_allclose(model.means[0, 1, 2], [100, 50, 7])
    np.testing.assert_allclose(model.variances[0, 1, 2], [4 / 3, 12, 0.5], rtol=1e-6)


def test_fit_splits_consecutive_groups():
    # 5 plates, 2 components: groups are plates 0-2 and 3-4 (numpy.array_split)
    levels = [10, 12, 14, 200, 204]  # group means 12 and 202, sample variances 4 and 8
    plates = np.stack([np.full((2, 3, 3), v, np.uint8) for v in levels])
    model = fit_background(plates, BackgroundConfig(components=2))
    np.testing.assert_allclose(model.means[:, 0, 0, 0], [12, 202])
    np.testing.assert_allclose(model.variances[:, 0, 0, 0], [4, 8])


def test_fit_matches_reference_and_floors(rng):
    plates = rng.integers(0, 256, (7, 4, 6, 3), dtype=np.uint8)
    plates[:, 0, 0] = 33  # constant pixel: variance 0 -> floor
    for k in (1, 2, 3, 7):
        cfg = BackgroundConfig(components=k, min_variance=2.5)
        model = fit_background(plates, cfg)
        means, var = fit_reference(plates, k, 2.5)
        np.testing.assert_allclose(model.means, means, rtol=1e-6)
        np.testing.assert_allclose(model.variances, var, rtol=1e-6)
        assert np.all(model.variances >= np.float32(2.5))
        np.testing.assert_allclose(model.variances[:, 0, 0], 2.5)


@pytest.mark.parametrize("k", [1, 3])
def test_fit_from_generator(rng, k):
    plates = rng.integers(0, 256, (6, 4, 5, 3), dtype=np.uint8)
    cfg = BackgroundConfig(components=k)
    want = fit_background(plates, cfg)
    for got in (
        fit_background((p for p in plates), cfg),  # buffered when k > 1
        fit_background((p for p in plates), cfg, count=6),  # streamed
        fit_background(list(plates), cfg),
    ):
        np.testing.assert_array_equal(got.means, want.means)
        np.testing.assert_array_equal(got.variances, want.variances)


def test_fit_errors(rng):
    cfg = BackgroundConfig(components=2)
    plate = rng.integers(0, 256, (4, 5, 3), dtype=np.uint8)
    with pytest.raises(InputError, match=r"plates\[1\].*\(4, 5\).*\(4, 4\)"):
        fit_background([plate, plate[:, :4], plate], BackgroundConfig())
    with pytest.raises(InputError, match=r"plates\[0\].*uint8.*float64"):
        fit_background([plate.astype(float)], BackgroundConfig())
    with pytest.raises(InputError, match=r"plates\[0\].*\(H, W, 3\).*\(4, 5\)"):
        fit_background([plate[..., 0]], BackgroundConfig())
    with pytest.raises(InputError, match=r"'plates': .*\(N, H, W, 3\).*\(4, 5, 3\)"):
        fit_background(plate, BackgroundConfig())
    with pytest.raises(InputError, match="at least config.components = 2 plates, got 1"):
        fit_background([plate], cfg)
    with pytest.raises(InputError, match="at least one plate"):
        fit_background(iter([]), BackgroundConfig())
    with pytest.raises(InputError, match=r"expected 3 plates \(count\), got 2"):
        fit_background(iter([plate, plate]), cfg, count=3)
    with pytest.raises(InputError, match=r"expected 1 plates \(count\), got more"):
        fit_background(iter([plate, plate]), BackgroundConfig(), count=1)
    with pytest.raises(InputError, match="'background.components': expected a value >= 1"):
        fit_background([plate], BackgroundConfig(components=0))
    with pytest.raises(InputError, match="'background.min_variance': expected a value > 0"):
        fit_background([plate], BackgroundConfig(min_variance=0.0))


# ---------------------------------------------------------------------------------------------
# Temporal median
# ---------------------------------------------------------------------------------------------


def test_median_background_known_values():
    # pixel (0, 0): 10 10 10 12 14 -> median 10, MAD 0 -> floor
    # pixel (0, 1): 0 10 20 30 40 -> median 20, |dev| 20 10 0 10 20 -> MAD 10
    frames = np.zeros((5, 1, 2, 3), np.uint8)
    frames[:, 0, 0] = np.array([10, 10, 10, 12, 14])[:, None]
    frames[:, 0, 1] = np.array([0, 10, 20, 30, 40])[:, None]
    model = median_background(iter(frames), BackgroundConfig(min_variance=0.25))
    assert model.source == "temporal median" and model.n_components == 1
    np.testing.assert_allclose(model.means[0, 0, :, 0], [10, 20])
    np.testing.assert_allclose(model.variances[0, 0, :, 0], [0.25, (MAD_TO_SIGMA * 10) ** 2])


def test_median_background_ignores_a_moving_person(rng):
    background = rng.integers(30, 220, (40, 50, 3), dtype=np.uint8)

    def frames():
        for t in range(1000):  # only the first median_frames * step are read
            frame = background.copy()
            frame[10:30, 2 * t : 2 * t + 8] = 255  # an 8-px-wide block moving right
            yield frame

    config = BackgroundConfig(median_frames=21)
    model = median_background(frames(), config, step=2)
    np.testing.assert_array_equal(model.means[0], background)
    # No noise: every MAD is zero, so every variance sits on the floor.
    np.testing.assert_allclose(model.variances, config.min_variance, rtol=1e-6)
    assert not foreground(background, model, 0.0).any()

    taken = []

    def counted():
        for t in range(100):
            taken.append(t)
            yield background

    median_background(counted(), BackgroundConfig(median_frames=5), step=3)
    assert taken == list(range(13))  # frames 0, 3, 6, 9, 12


def test_median_background_errors(rng):
    with pytest.raises(InputError, match="at least one frame"):
        median_background([], BackgroundConfig())
    with pytest.raises(InputError, match="step"):
        median_background([np.zeros((2, 2, 3), np.uint8)], BackgroundConfig(), step=0)
    with pytest.raises(InputError, match=r"frames\[1\].*size"):
        median_background(
            [np.zeros((2, 2, 3), np.uint8), np.zeros((2, 3, 3), np.uint8)], BackgroundConfig()
        )


# ---------------------------------------------------------------------------------------------
# Mean image, model checks, wrapper errors
# ---------------------------------------------------------------------------------------------


def test_background_mean_image():
    means = np.zeros((2, 1, 3, 3), np.float32)
    means[0, 0, :, 0] = [10.2, 254.9, 0.0]
    means[1, 0, :, 0] = [20.0, 255.0, 1.2]
    model = BackgroundModel(means, np.ones_like(means), "plates")
    out = background_mean_image(model)
    assert out.dtype == np.uint8 and out.shape == (1, 3, 3)
    assert out[0, :, 0].tolist() == [15, 255, 1]  # 15.1, 254.95, 0.6 rounded


def test_model_checks():
    ok = np.ones((1, 2, 2, 3), np.float32)
    with pytest.raises(InputError, match="'means': expected dtype float32, got float64"):
        BackgroundModel(ok.astype(np.float64), ok, "plates")
    with pytest.raises(InputError, match=r"'variances': expected the shape of means"):
        BackgroundModel(ok, ok[:, :1], "plates")
    with pytest.raises(InputError, match=r"'means': expected .*\(K, H, W, 3\).*\(2, 2, 3\)"):
        BackgroundModel(ok[0], ok, "plates")
    with pytest.raises(InputError, match="'variances': expected finite values"):
        BackgroundModel(ok, ok * 0, "plates")
    with pytest.raises(InputError, match="source"):
        BackgroundModel(ok, ok, "video")


def test_wrapper_errors(rng):
    model = random_model(rng, 1, 4, 5)
    with pytest.raises(InputError, match=r"'image': expected an RGB image of shape \(H, W, 3\)"):
        log_likelihood(np.zeros((4, 5), np.uint8), model)
    with pytest.raises(InputError, match="'image': expected dtype uint8, got float32"):
        foreground(np.zeros((4, 5, 3), np.float32), model, 0.0)
    with pytest.raises(InputError, match=r"'image': expected size \(H, W\) = \(4, 5\).*\(5, 4\)"):
        foreground(np.zeros((5, 4, 3), np.uint8), model, 0.0)
    with pytest.raises(
        InputError, match="'log10_delta': expected one number .*log10_delta_baseline"
    ):
        foreground(np.zeros((4, 5, 3), np.uint8), model, (80.0, 60.0))
    with pytest.raises(InputError, match="'log10_delta': expected a finite number"):
        foreground(np.zeros((4, 5, 3), np.uint8), model, math.inf)
