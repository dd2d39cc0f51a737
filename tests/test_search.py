"""Method 4's search (partitions, spread, prior, refinement, swap moves) on a toy cost."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from humantrack.body.layout import DOF_NAMES, N_DOF, dof_index, lower_limits, upper_limits
from humantrack.errors import InputError
from humantrack.tracking.apf import AnnealedParticleFilter, APFConfig
from humantrack.tracking.body_model import default_sigma, sigma_from_states
from humantrack.tracking.motion_prior import MotionPrior, learn_motion_prior
from humantrack.tracking.refine import SWAPS, refine_state, swapped_states
from humantrack.tracking.search import (
    PARTITIONS,
    SearchConfig,
    SearchFilter,
    make_filter,
    partition_index,
)


class Quadratic:
    """Cost ``sum ((x - target) / scale)^2`` within the body's limits."""

    def __init__(self, target: np.ndarray, scale: np.ndarray) -> None:
        self.target, self.scale = target, scale
        self.lower, self.upper = lower_limits(), upper_limits()
        self.calls = 0

    def log_likelihood(self, states: np.ndarray) -> np.ndarray:
        self.calls += len(states)
        return -np.sum(((states - self.target) / self.scale) ** 2, axis=1)


def _start() -> np.ndarray:
    x = np.clip(np.zeros(N_DOF), lower_limits(), upper_limits())
    x[2] = 900.0
    return x


def _target(rng: np.random.Generator) -> np.ndarray:
    sigma = default_sigma()
    x = _start() + 1.5 * sigma * rng.standard_normal(N_DOF)
    return np.clip(x, lower_limits(), upper_limits())


@pytest.mark.parametrize("name", list(PARTITIONS))
def test_partitions_cover_every_entry_once_torso_first(name):
    groups = partition_index(name)
    joined = np.concatenate(groups)
    assert sorted(joined.tolist()) == list(range(N_DOF))
    if name != "none":
        assert groups[0].tolist() == list(range(12))  # root, waist, neck
    with pytest.raises(InputError):
        partition_index("spine")


def test_all_switches_off_is_the_papers_filter():
    assert not SearchConfig().active
    assert type(make_filter(APFConfig(), SearchConfig())) is AnnealedParticleFilter
    assert isinstance(make_filter(APFConfig(), SearchConfig(refine_iterations=1)), SearchFilter)


def test_mocap_prior_is_required_when_asked_for():
    with pytest.raises(InputError, match="MotionPrior"):
        SearchFilter(APFConfig(), SearchConfig(prior="mocap"))


@pytest.mark.parametrize(
    "search",
    [
        SearchConfig(partitions="torso_limbs", torso_layers=3, limb_layers=2),
        SearchConfig(partitions="chains", torso_layers=2, limb_layers=2, spread=0.7),
        SearchConfig(prior="mocap", refine_iterations=5, swap_moves=True),
    ],
    ids=["partitions", "chains+spread", "prior+refine"],
)
def test_search_approaches_the_optimum_and_repeats_bit_for_bit(search):
    rng = np.random.default_rng(1)
    target = _target(rng)
    sigma = default_sigma()
    model = Quadratic(target, sigma)
    prior = MotionPrior(np.diag(sigma**2))
    filt = SearchFilter(APFConfig(particles=60), search, prior)
    layers = []
    out = filt.step(_start()[None], None, model, sigma, np.random.default_rng(7),
                    lambda m, p, w, b: layers.append(m))  # fmt: skip
    again = filt.step(_start()[None], None, model, sigma, np.random.default_rng(7))
    np.testing.assert_array_equal(out.estimate, again.estimate)
    np.testing.assert_array_equal(out.particles, again.particles)
    assert layers == list(range(sum(filt.layers), 0, -1)) == list(range(len(out.betas), 0, -1))
    start_cost = -model.log_likelihood(_start()[None])[0]
    end_cost = -model.log_likelihood(out.estimate[None])[0]
    assert end_cost < 0.75 * start_cost, (start_cost, end_cost)
    assert np.all(out.particles >= model.lower) and np.all(out.particles <= model.upper)
    assert np.isclose(np.logaddexp.reduce(out.log_weights), 0.0)


def test_refinement_never_raises_the_cost_and_reaches_a_near_optimum():
    rng = np.random.default_rng(3)
    target = _target(rng)
    sigma = default_sigma()
    model = Quadratic(target, sigma)
    start = np.clip(target + 0.8 * sigma * rng.standard_normal(N_DOF), model.lower, model.upper)
    c0 = -model.log_likelihood(start[None])[0]
    x = refine_state(model, start[None], 0.5 * sigma, 30, partition_index("chains"))
    c1 = -model.log_likelihood(x[None])[0]
    assert c1 <= c0 and c1 < 0.02 * c0, (c0, c1)
    assert np.all(x >= model.lower) and np.all(x <= model.upper)
    # zero iterations: the best start is returned unchanged
    worse = start + sigma
    np.testing.assert_array_equal(
        refine_state(model, np.stack([worse, start]), sigma, 0, [np.arange(N_DOF)]), start
    )


def test_swap_moves_exchange_left_and_right_limbs():
    x = np.zeros(N_DOF)
    x[dof_index("hip_l_flexion")] = 0.6
    x[dof_index("knee_r_flexion")] = 1.1
    x[dof_index("elbow_l_flexion")] = 0.9
    legs, arms, both = swapped_states(x)
    assert legs[dof_index("hip_r_flexion")] == 0.6 and legs[dof_index("knee_l_flexion")] == 1.1
    assert legs[dof_index("elbow_l_flexion")] == 0.9  # arms untouched
    assert arms[dof_index("elbow_r_flexion")] == 0.9 and arms[dof_index("hip_l_flexion")] == 0.6
    assert both[dof_index("elbow_r_flexion")] == 0.9 and both[dof_index("hip_r_flexion")] == 0.6
    for perm in SWAPS.values():
        np.testing.assert_array_equal(perm[perm], np.arange(N_DOF))  # an exchange, its own inverse
        moved = [DOF_NAMES[i] for i in np.flatnonzero(perm != np.arange(N_DOF))]
        assert all("_l_" in n or "_r_" in n for n in moved)
    # a crossed-over estimate is put right by the swap move, not by small steps
    sigma = default_sigma()
    target = np.clip(_start(), lower_limits(), upper_limits())
    target[dof_index("hip_l_flexion")], target[dof_index("hip_r_flexion")] = 0.5, -0.3
    crossed = target[SWAPS["legs"]]
    model = Quadratic(target, sigma)
    steps = 0.1 * sigma
    stuck = refine_state(model, crossed[None], steps, 0, [np.arange(N_DOF)])
    fixed = refine_state(model, crossed[None], steps, 0, [np.arange(N_DOF)], swap_moves=True)
    np.testing.assert_array_equal(stuck, crossed)
    np.testing.assert_allclose(fixed, target)


def test_motion_prior_diagonal_is_sigma_from_states_and_blocks_are_marginals():
    rng = np.random.default_rng(0)
    walk = np.cumsum(rng.normal(0.0, 0.02, (200, N_DOF)), axis=0)
    knee = 0.8 * walk[:, dof_index("hip_l_flexion")] + rng.normal(0.0, 1e-3, 200)
    walk[:, dof_index("knee_l_flexion")] = knee
    diag = learn_motion_prior(walk, gain=2.0, shrink=1.0)
    np.testing.assert_allclose(diag.std, sigma_from_states(walk, gain=2.0), rtol=1e-12)
    full = learn_motion_prior([walk[:100], walk[100:]], gain=2.0, shrink=0.0)
    i, j = dof_index("hip_l_flexion"), dof_index("knee_l_flexion")
    corr = full.covariance[i, j] / np.sqrt(full.covariance[i, i] * full.covariance[j, j])
    assert corr > 0.99
    assert full.covariance[0, 5] == 0.0 and full.covariance[1, 7] == 0.0  # travel decorrelated
    index = np.array([i, j])
    chol = full.cholesky(index)
    np.testing.assert_allclose(chol @ chol.T, full.covariance[np.ix_(index, index)])
    with pytest.raises(InputError):
        learn_motion_prior(walk[:1])
    with pytest.raises(InputError, match="positive definite"):
        MotionPrior(np.zeros((N_DOF, N_DOF)))


def test_search_setting_round_trips_through_the_config():
    from humantrack.config import METHOD4, load_config, parse_override

    config = load_config(None, [parse_override("tracker.search.refine_iterations=3")])
    assert config.tracker.search == replace(METHOD4.search, refine_iterations=3)
    with pytest.raises(Exception, match="tracker.search.partitions"):
        load_config(None, [parse_override("tracker.search.partitions=spine")])


def test_pooled_moments_give_the_prior_of_the_states():
    from humantrack.tracking.motion_prior import prior_from_moments, step_moments

    rng = np.random.default_rng(2)
    a = np.cumsum(rng.normal(0.0, 0.02, (50, N_DOF)), axis=0)
    b = np.cumsum(rng.normal(0.0, 0.03, (80, N_DOF)), axis=0)
    pooled = prior_from_moments([step_moments(a), step_moments(b)])
    np.testing.assert_allclose(pooled.covariance, learn_motion_prior([a, b]).covariance, rtol=1e-12)


@pytest.mark.slow
def test_the_bundled_step_moments_match_the_motion_capture():
    from humantrack.datasets import CMU_CLIPS, data_dir
    from humantrack.jobs.motion_prior import MOMENTS_FILE, clip_step_moments

    with np.load(data_dir() / MOMENTS_FILE) as data:
        for clip in CMU_CLIPS:
            moment, steps = clip_step_moments(clip)
            # The moments come from a least-squares retargeting fit: another NumPy or SciPy
            # release moves their last digits (measured 2026-12-22 with NumPy 2.4.6 and SciPy
            # 1.17.1: up to 4.7e-7 relative, 1.9e-10 absolute), so they are compared to 1e-6.
            np.testing.assert_allclose(data[clip], moment, rtol=1e-6, atol=1e-9)
            assert int(data[f"{clip}_steps"]) == steps


def test_expanding_steps_reach_a_far_optimum_in_fewer_rounds():
    rng = np.random.default_rng(5)
    target = _target(rng)
    sigma = default_sigma()
    model = Quadratic(target, sigma)
    start = np.clip(target + 2.0 * sigma, model.lower, model.upper)  # far, against small steps

    def cost(x):
        return -model.log_likelihood(x[None])[0]

    groups = partition_index("chains")
    fixed = refine_state(model, start[None], 0.05 * sigma, 12, groups)
    grown = refine_state(model, start[None], 0.05 * sigma, 12, groups, expand=2.0)
    assert cost(grown) <= cost(start) and cost(fixed) <= cost(start)
    assert cost(grown) < 0.1 * cost(fixed), (cost(fixed), cost(grown))
    # expand=1 is the refinement without growth, bit for bit
    np.testing.assert_array_equal(
        refine_state(model, start[None], 0.05 * sigma, 12, groups, expand=1.0), fixed
    )
    with pytest.raises(InputError, match="expand"):
        refine_state(model, start[None], sigma, 1, groups, expand=0.5)


def test_expand_moved_grows_only_the_steps_the_accepted_move_used():
    """Round 2's trial batch shows each entry's step: doubled where round 1's accepted move
    changed the entry, unchanged elsewhere (and doubled everywhere without ``expand_moved``)."""
    rng = np.random.default_rng(2)
    sigma = default_sigma()
    target = _target(rng)
    start = target.copy()
    far = [dof_index("shoulder_l_flexion"), dof_index("knee_r_flexion")]
    start[far] = target[far] - 2.0 * sigma[far]  # only these two can improve
    steps = 0.05 * sigma
    for moved_only in (True, False):
        model = Quadratic(target, sigma)
        batches = []
        inner = model.log_likelihood

        def record(states, inner=inner, batches=batches):
            batches.append(np.array(states))
            return inner(states)

        model.log_likelihood = record
        refine_state(model, start[None], steps, 2, [np.arange(N_DOF)], expand=2.0,
                     expand_moved=moved_only)  # fmt: skip
        second = batches[3]  # starts, round 1's trials, round 1's combinations, round 2's trials
        n = N_DOF
        used = 0.5 * (second[np.arange(n), np.arange(n)] - second[n + np.arange(n), np.arange(n)])
        inside = (second[:n].max(0) < model.upper) & (second[n:].min(0) > model.lower)
        grown = np.zeros(n, dtype=bool)
        grown[far] = True
        expected = np.where(grown | (not moved_only), 2.0, 1.0) * steps
        np.testing.assert_allclose(used[inside], expected[inside])
