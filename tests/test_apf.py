"""Annealed particle filter (humantrack.tracking.apf): properties, toy convergence, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.errors import InputError
from humantrack.tracking import (
    AnnealedParticleFilter,
    APFConfig,
    TrackingModel,
    find_beta,
    survival_rate,
    systematic_resample,
)

X0 = np.array([0.3, -0.2, 0.5])
S = 0.05  # likelihood width of the toy model


class Gaussian:
    """Toy model: log p(y|x) = -|x - x0|^2 / (2 s^2), optional box limits and half-space."""

    def __init__(self, x0=X0, s=S, lower=None, upper=None, valid_halfspace=False):
        d = len(x0)
        self.x0 = np.asarray(x0, dtype=float)
        self.s = s
        self.lower = np.full(d, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        self.upper = np.full(d, np.inf) if upper is None else np.asarray(upper, dtype=float)
        if valid_halfspace:
            self.valid = lambda x: x[:, 0] <= 0.25

    def log_likelihood(self, states):
        return -np.sum((states - self.x0) ** 2, axis=1) / (2 * self.s**2)


def _run(seed, model=None, config=None, start=None, sigma=0.5, callback=None):
    rng = np.random.default_rng(seed)
    start = rng.normal(0.0, 1.0, (200, 3)) if start is None else start
    apf = AnnealedParticleFilter(config)
    model = Gaussian() if model is None else model
    return apf.step(start, None, model, np.full(3, sigma), rng, callback=callback)


def test_toy_model_satisfies_protocol():
    assert isinstance(Gaussian(), TrackingModel)


@pytest.mark.parametrize("seed", range(5))
def test_survival_rate_and_ess_bounds(seed):
    rng = np.random.default_rng(seed)
    n = 50
    for scale in (0.0, 0.1, 1.0, 10.0, 1000.0):
        lw = rng.normal(0.0, scale, n)
        lw[rng.random(n) < 0.2] = -np.inf  # zero weights allowed
        lw[0] = 0.0
        s = survival_rate(lw)
        assert 1.0 / n <= s <= 1.0
        assert 1.0 <= s * n <= n  # ESS
    assert survival_rate(np.zeros(n)) == pytest.approx(1.0)
    one = np.full(n, -np.inf)
    one[3] = 0.0
    assert survival_rate(one) == pytest.approx(1.0 / n)
    # invariant to an additive constant
    lw = rng.normal(size=n)
    assert survival_rate(lw + 1e6) == pytest.approx(survival_rate(lw))


@pytest.mark.parametrize("seed", range(10))
def test_find_beta_hits_target_within_tolerance(seed):
    rng = np.random.default_rng(seed)
    ll = rng.normal(0.0, rng.uniform(0.5, 50.0), 200) - 1e4  # far from zero: safe shift
    tol = 1e-5
    beta, surv = find_beta(ll, 0.5, 0.0, 1000.0, tol)
    assert 0.0 < beta < 1000.0
    shifted = ll - ll.max()
    # the crossing lies within tol of beta (survival does not increase with beta)
    assert survival_rate((beta - tol) * shifted) >= 0.5 >= survival_rate((beta + tol) * shifted)
    assert surv == pytest.approx(survival_rate(beta * shifted))
    assert abs(surv - 0.5) < 0.01


def test_find_beta_returns_bound_when_unattainable():
    # equal likelihoods: every beta keeps everything, so the upper bound comes back
    beta, surv = find_beta(np.full(20, -3.0), 0.5, 0.0, 1000.0, 1e-5)
    assert beta == 1000.0 and surv == pytest.approx(1.0)
    # tiny spread: even beta = hi keeps more than the target
    beta, surv = find_beta(np.array([0.0, -1e-9, -2e-9]), 0.5, 0.0, 10.0, 1e-5)
    assert beta == 10.0 and surv > 0.5
    # lower bound already below the target: lo comes back
    ll = np.array([0.0, -100.0, -100.0, -100.0])
    beta, surv = find_beta(ll, 0.5, 1.0, 10.0, 1e-5)
    assert beta == 1.0 and surv < 0.5
    # target below 1/N is never reached
    beta, surv = find_beta(np.linspace(0, -5, 10), 0.05, 0.0, 1000.0, 1e-5)
    assert beta == 1000.0 and surv >= 0.1 - 1e-12


@pytest.mark.parametrize("seed", range(10))
def test_systematic_resampling_offspring_within_one(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 300))
    lw = rng.normal(0.0, 3.0, n)
    lw[rng.random(n) < 0.1] = -np.inf
    lw[0] = 0.0
    w = np.exp(lw - lw.max())
    w /= w.sum()
    idx = systematic_resample(lw, rng)
    assert idx.shape == (n,) and idx.min() >= 0 and idx.max() < n
    counts = np.bincount(idx, minlength=n)
    assert np.all(np.abs(counts - n * w) < 1.0 + 1e-9)
    assert np.all(counts[np.isneginf(lw)] == 0)
    # different number of draws
    idx = systematic_resample(lw, rng, 3 * n)
    assert np.all(np.abs(np.bincount(idx, minlength=n) - 3 * n * w) < 1.0 + 1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_toy_gaussian_converges_in_one_step(seed):
    layers = []
    result = _run(seed, callback=lambda m, x, lw, b: layers.append((m, x.shape, lw.shape, b)))
    # bound: 3 s after one frame from N(0, I), measured max 2 s over 300 seeds
    assert np.linalg.norm(result.estimate - X0) < 3 * S
    assert np.allclose(result.survival, 0.5, atol=2e-3)
    assert [m for m, *_ in layers] == [5, 4, 3, 2, 1]
    assert all(shape == (200, 3) and lw == (200,) for _, shape, lw, _ in layers)
    assert np.array_equal([b for *_, b in layers], result.betas)
    assert np.all(np.diff(result.betas) > 0)  # narrower clouds need sharper annealing here
    assert result.particles.shape == (200, 3) and result.log_weights.shape == (200,)
    assert np.exp(result.log_weights).sum() == pytest.approx(1.0)
    w = np.exp(result.log_weights)
    assert np.allclose(result.estimate, w @ result.particles)  # eq. 4
    assert result.log_likelihoods == pytest.approx(Gaussian().log_likelihood(result.particles))


def test_second_frame_starts_from_bottom_layer_and_improves():
    rng = np.random.default_rng(7)
    apf = AnnealedParticleFilter()
    model, sigma = Gaussian(), np.full(3, 0.5)
    r1 = apf.step(rng.normal(0.0, 1.0, (200, 3)), None, model, sigma, rng)
    r2 = apf.step(r1.particles, r1.log_weights, model, sigma, rng)
    assert np.linalg.norm(r2.estimate - X0) < 2 * S
    # a single start pose (1, D) is allowed
    r3 = apf.step(X0[None, :] + 1.0, None, model, sigma, rng)
    assert r3.particles.shape == (200, 3)


def test_limits_and_valid_are_respected():
    lower, upper = np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 0.4])
    model = Gaussian(lower=lower, upper=upper, valid_halfspace=True)
    seen = []

    def check(m, x, lw, beta):
        seen.append(m)
        assert np.all((x >= lower) & (x <= upper))
        assert np.all(np.isneginf(lw[x[:, 0] > 0.25]))
        assert not x.flags.writeable

    start = np.tile([0.0, 0.0, 0.2], (200, 1))
    result = _run(1, model=model, start=start, sigma=1.0, callback=check)
    assert seen == [5, 4, 3, 2, 1]
    assert np.all((result.particles >= lower) & (result.particles <= upper))
    assert np.all(result.particles[np.isfinite(result.log_weights), 0] <= 0.25)
    assert np.all((result.estimate >= lower) & (result.estimate <= upper))


def test_clipping_after_max_redraws():
    lower, upper = np.full(3, -0.01), np.full(3, 0.01)
    model = Gaussian(x0=np.zeros(3), lower=lower, upper=upper)
    config = APFConfig(layers=2, particles=100, max_redraws=0)
    result = _run(2, model=model, config=config, start=np.zeros((1, 3)), sigma=1.0)
    assert result.clipped[0] > 50  # almost every draw leaves a box of half-width 0.01 sigma
    assert np.all((result.particles >= lower) & (result.particles <= upper))
    assert np.all(np.isfinite(result.log_weights))  # clipped states are valid, so weighted


def test_same_seed_bit_identical_other_seed_differs():
    a, b, c = _run(11), _run(11), _run(12)
    for name in ("estimate", "particles", "log_weights", "betas", "survival"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.particles, c.particles)
    assert not np.array_equal(a.estimate, c.estimate)


def test_shape_errors_are_named():
    apf = AnnealedParticleFilter(APFConfig(layers=2, particles=10))
    rng = np.random.default_rng(0)
    model, x, s = Gaussian(), np.zeros((10, 3)), np.ones(3)
    with pytest.raises(InputError, match="previous_particles.*shape"):
        apf.step(np.zeros(3), None, model, s, rng)
    with pytest.raises(InputError, match="previous_log_weights.*\\(10,\\)"):
        apf.step(x, np.zeros(9), model, s, rng)
    with pytest.raises(InputError, match="sigma.*\\(3,\\)"):
        apf.step(x, None, model, np.ones(2), rng)
    with pytest.raises(InputError, match="upper.*\\(3,\\)"):
        apf.step(x, None, Gaussian(upper=np.ones(2)), s, rng)

    class BadModel(Gaussian):
        def log_likelihood(self, states):
            return np.zeros((states.shape[0], 1))

    with pytest.raises(InputError, match="log_likelihood returned shape"):
        apf.step(x, None, BadModel(), s, rng)
    with pytest.raises(InputError, match="log_weights"):
        survival_rate(np.zeros((2, 2)))
    with pytest.raises(InputError, match="-inf"):
        systematic_resample(np.full(4, -np.inf), rng)
    with pytest.raises(InputError, match="layers"):
        APFConfig(layers=0)
    with pytest.raises(InputError, match="alpha"):
        APFConfig(alpha=0.0)


def test_states_valid_rejects_after_clipping_get_zero_weight():
    model = Gaussian(x0=np.zeros(3), valid_halfspace=True)  # valid: x[0] <= 0.25
    config = APFConfig(layers=1, particles=100, max_redraws=0)
    start = np.tile([0.25, 0.0, 0.0], (1, 1))
    result = _run(3, model=model, config=config, start=start, sigma=1.0)
    bad = result.particles[:, 0] > 0.25
    assert result.clipped[0] == np.count_nonzero(bad) > 0  # no limits: clipping cannot help
    assert np.all(np.isneginf(result.log_weights[bad]))
    assert np.all(np.isfinite(result.log_weights[~bad]))


def _numpy_find_beta(ll: np.ndarray, target: float, lo: float, hi: float, tol: float):
    """Independent NumPy reference of the bisection: survival rates through log-sum-exp."""

    def surv(beta: float) -> float:
        shifted = ll - ll.max()
        with np.errstate(invalid="ignore"):
            lw = np.where(np.isneginf(shifted), -np.inf, beta * shifted)
        m = lw.max()
        lse = m + np.log(np.exp(lw - m).sum())
        lse2 = 2 * m + np.log(np.exp(2 * lw - 2 * m).sum())
        return float(np.clip(np.exp(2 * lse - lse2 - np.log(ll.size)), 1 / ll.size, 1.0))

    if surv(lo) <= target:
        return lo, surv(lo)
    if surv(hi) >= target:
        return hi, surv(hi)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if surv(mid) > target else (lo, mid)
    return 0.5 * (lo + hi), surv(0.5 * (lo + hi))


@pytest.mark.parametrize("seed", range(4))
def test_beta_kernel_matches_py_func_and_numpy_reference(seed):
    from humantrack.tracking import _apf_kernels

    rng = np.random.default_rng(seed)
    ll = rng.normal(0.0, 3.0, 200)
    ll[rng.random(200) < 0.1] = -np.inf
    shifted = ll - ll.max()
    for target in (0.5, 0.2, 0.9):
        got = _apf_kernels._bisect_beta(shifted, target, 0.0, 1000.0, 1e-5)
        assert got == _apf_kernels._bisect_beta.py_func(shifted, target, 0.0, 1000.0, 1e-5)
        ref = _numpy_find_beta(ll, target, 0.0, 1000.0, 1e-5)
        assert got[0] == pytest.approx(ref[0], abs=2e-5)
        assert got[1] == pytest.approx(ref[1], rel=1e-9, abs=1e-4)
        assert find_beta(ll, target, 0.0, 1000.0, 1e-5) == got


@pytest.mark.parametrize("max_redraws", [0, 3, 20])
def test_diffusion_kernel_matches_py_func_and_numpy_path(max_redraws):
    """The compiled diffusion within limits draws what the NumPy loop draws, in its order: the
    same states to the bit, the same clipped count, and the generator left in the same state."""
    from humantrack.tracking import _apf_kernels
    from humantrack.tracking.apf import _diffuse

    d = 6
    lower = np.array([-1.0, -np.inf, 0.0, -0.5, -2.0, 0.0])
    upper = np.array([1.0, np.inf, 0.3, 0.5, 2.0, 0.05])
    std = np.array([0.4, 1.0, 0.2, 0.3, 0.0, 0.1])
    parents = np.random.default_rng(9).uniform(-0.3, 0.3, (150, d))
    parents[:, 2] = 0.05  # near a limit: many redraws
    parents[:, 5] = 0.0

    def accept_all(states):
        return np.ones(len(states), dtype=bool)

    rngs = [np.random.default_rng(11) for _ in range(3)]
    x_kernel, ok_kernel, clipped_kernel = _diffuse(
        parents, std, lower, upper, None, rngs[0], max_redraws
    )
    x_numpy, ok_numpy, clipped_numpy = _diffuse(
        parents, std, lower, upper, accept_all, rngs[1], max_redraws
    )
    x_py = np.empty_like(parents)
    clipped_py = _apf_kernels._diffuse_within_limits.py_func(
        parents, std, lower, upper, rngs[2], max_redraws, x_py
    )
    np.testing.assert_array_equal(x_kernel, x_numpy)
    np.testing.assert_array_equal(x_kernel, x_py)
    assert clipped_kernel == clipped_numpy == clipped_py
    assert clipped_kernel > 0  # the clipping branch is exercised too
    assert ok_kernel.all() and ok_numpy.all()
    assert np.all((x_kernel >= lower) & (x_kernel <= upper))
    assert rngs[0].bit_generator.state == rngs[1].bit_generator.state
    assert rngs[0].bit_generator.state == rngs[2].bit_generator.state
