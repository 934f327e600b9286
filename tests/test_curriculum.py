"""Curriculum rules on hand-built episode outcomes, and the random-action baseline."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envs import curriculum

KEY = jax.random.PRNGKey(0)
BASELINE = jnp.array([0.9, 0.95, 0.97, 0.99])


def _next(band, success, ratio, mode="relaxed", key=KEY):
    return int(curriculum.next_band(jnp.array(band), jnp.array(success), jnp.array(ratio), BASELINE,
                                    key, num_bands=4, mode=mode))


def test_relaxed_rule_promotes_on_success_and_demotes_only_below_random():
    assert _next(1, True, 0.1) == 2
    assert _next(1, False, 0.5) == 1  # failed but beat random actions (0.95): stays
    assert _next(1, False, 0.95) == 0  # no better than random: demoted
    assert _next(0, False, 1.0) == 0  # cannot go below band 0


def test_demotion_margin_asks_to_beat_random_by_that_much():
    def nxt(ratio, margin):
        return int(curriculum.next_band(jnp.array(2), jnp.array(False), jnp.array(ratio), BASELINE,
                                        KEY, num_bands=4, mode="relaxed", demotion_margin=margin))
    assert nxt(0.85, 0.0) == 2  # beat random actions (0.97): stays
    assert nxt(0.85, 0.2) == 1  # but not by 0.2: demoted
    assert nxt(0.75, 0.2) == 2  # by more than 0.2: stays
    assert int(curriculum.next_band(jnp.array(2), jnp.array(True), jnp.array(0.9), BASELINE, KEY,
                                    num_bands=4, mode="relaxed", demotion_margin=0.2)) == 3


def test_standard_rule_demotes_every_failure():
    assert _next(2, True, 0.1, "standard") == 3
    assert _next(2, False, 0.5, "standard") == 1


def test_fixed_mode_keeps_the_band():
    assert _next(2, True, 0.0, "fixed") == 2 and _next(2, False, 1.0, "fixed") == 2


def test_solving_the_hardest_band_sends_to_a_random_band():
    bands = {_next(3, True, 0.0, key=jax.random.PRNGKey(k)) for k in range(40)}
    assert bands == {0, 1, 2, 3}
    assert _next(3, False, 0.5) == 3


def test_unknown_mode_is_rejected():
    with pytest.raises(ValueError, match="unknown curriculum mode 'easy'"):
        _next(0, True, 0.0, "easy")


def test_velocity_rule():
    def nxt(band, walked, commanded):
        return int(curriculum.next_band_velocity(jnp.array(band), jnp.array(walked),
                                                 jnp.array(commanded), 4.0, KEY, num_bands=4))
    assert nxt(1, 2.5, 4.0) == 2  # over half a 4 m tile
    assert nxt(1, 1.0, 4.0) == 0  # under half of the commanded 4 m
    assert nxt(1, 1.9, 3.0) == 1


def test_random_baseline_is_measured_per_band(stones_env):
    baseline = np.asarray(jax.jit(curriculum.measure_random_baseline, static_argnums=(0, 1))(
        stones_env, 4, jax.random.PRNGKey(1)))
    assert baseline.shape == (2,)
    # Random actions make little progress toward targets 0.5-1.5 m away.
    assert np.all(baseline > 0.6) and np.all(baseline < 1.5)


def test_review_episodes_play_below_the_frontier_and_leave_it():
    frontier = jnp.array(3, jnp.int32)
    assert int(curriculum.episode_band(frontier, KEY, 0.0)) == 3
    draws = np.array([int(curriculum.episode_band(frontier, jax.random.PRNGKey(k), 0.5))
                      for k in range(400)])
    assert set(draws) == {0, 1, 2, 3}
    # Half are reviews, a quarter of which draw the frontier itself: 3/8 below it.
    assert abs(np.mean(draws < 3) - 0.375) < 0.08
    assert int(curriculum.episode_band(jnp.array(0, jnp.int32), KEY, 0.9)) == 0
    # The rule moves the frontier only after an episode played on it.
    assert int(curriculum.next_frontier(frontier, jnp.array(3), jnp.array(2))) == 2
    assert int(curriculum.next_frontier(frontier, jnp.array(1), jnp.array(0))) == 3
