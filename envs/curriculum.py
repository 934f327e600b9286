"""Terrain curriculum: pure update rules for a robot's tile band when its episode ends.

Both rules promote a robot that reached its target (no fall, within the success radius at the end)
and send a robot that solved the hardest band to a uniformly random band.

* `relaxed` (the paper's): demote only when the policy did no better than random actions. The measure
  is the remaining-distance ratio `d_end / d_start` (distance to the target at the episode's end over
  the distance at its start; an early fall ends the episode, so its ratio is taken there). Random
  actions get `random_baseline[band]`, the mean ratio that uniform random actions reach on that band,
  measured by `measure_random_baseline` before training (1.0, "no progress", until measured). A
  robot is demoted when its ratio is at least that; otherwise it stays on its band until it succeeds.
  `demotion_margin` (0 in the paper) asks it to beat random actions by that much: it is demoted
  when its ratio is at least `random_baseline[band] - demotion_margin`. With the paper's 0, a
  Balance-Beams robot keeps level 7 by closing more than the 1.3 % of its distance that random
  actions close there (ratio 0.987): over 1208-1454, 56 % of the episodes were played on level 7,
  where none succeeded, at a mean ratio of 0.836, and levels 3-6 were lost (results/rev4_h100.md).
  With 0.2, over 61 iterations from the same 1207, the robots whose band was level 7 fell from
  57.4 % to 9.6 %, most back to level 6 (results/rev5_h200.md). `configs/s2.py` and
  `configs/bb.py` use 0.2; the longer A/B that made it their setting is in
  `configs.common.keep_the_lower_levels`.
* `standard` (Rudin et al. 2022, the paper's "w/o curriculum" ablation): demote whenever the robot did
  not reach its target.
* `fixed`: robots stay on their band (evaluation on given levels).

Review episodes (`review_fraction`, 0 in the paper): the band a rule moves is the robot's frontier,
and each new episode is played on it, or with probability `review_fraction` on a band drawn
uniformly from 0 to the frontier. A review episode below the frontier leaves the frontier where it
is. The Stones-2Rows specialist spent 80-93 % of its episodes on levels 6-7, where few robots reach
the target and standing at it is rarely practised (results/s2_pace_cpu.md); review episodes give it
episodes that arrive without moving the frontier back.

The curriculum state is the per-env frontier in the env state (`info["frontier"]`; `info["band"]`
is the band the current episode is played on, the same without review) and the per-band baseline
(`info["random_baseline"]`); nothing lives in Python objects.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

MODES = ("relaxed", "standard", "fixed")


def next_band(band: jax.Array, success: jax.Array, distance_ratio: jax.Array,
              random_baseline: jax.Array, rng: jax.Array, *, num_bands: int,
              mode: str, demotion_margin: float = 0.0) -> jax.Array:
    """The band of a robot's next episode.

    Args:
      band: int32 [] current band.
      success: bool [] reached the target without falling.
      distance_ratio: float [] remaining distance over start distance.
      random_baseline: float [num_bands] the ratio random actions reach per band.
      rng: key for the random band after solving the hardest one.
      num_bands: number of bands.
      mode: "relaxed", "standard" or "fixed".
      demotion_margin: "relaxed" demotes a failed robot whose ratio is at least
        `random_baseline[band] - demotion_margin`.
    """
    if mode == "fixed":
        return band
    if mode == "relaxed":
        demote = (~success) & (distance_ratio >= random_baseline[band] - demotion_margin)
    elif mode == "standard":
        demote = ~success
    else:
        raise ValueError(f"unknown curriculum mode {mode!r}; expected one of {MODES}")
    stepped = jnp.clip(band + success.astype(jnp.int32) - demote.astype(jnp.int32), 0, num_bands - 1)
    solved_hardest = success & (band == num_bands - 1)
    random_band = jax.random.randint(rng, (), 0, num_bands)
    return jnp.where(solved_hardest, random_band, stepped).astype(jnp.int32)


def next_frontier(frontier: jax.Array, band: jax.Array, moved: jax.Array) -> jax.Array:
    """The frontier after an episode on `band` whose rule gave `moved`: the rule moves the frontier
    only when the episode was played on it (a review episode below it leaves it), int32 []."""
    return jnp.where(band == frontier, moved, frontier).astype(jnp.int32)


def episode_band(frontier: jax.Array, rng: jax.Array, review_fraction: float) -> jax.Array:
    """The band of the next episode, int32 []: the frontier, or with probability `review_fraction`
    a band uniform over 0..frontier (a review episode; it may draw the frontier itself)."""
    if review_fraction == 0.0:
        return frontier
    review_key, band_key = jax.random.split(rng)
    review = jax.random.bernoulli(review_key, review_fraction)
    lower = jax.random.randint(band_key, (), 0, frontier + 1)
    return jnp.where(review, lower, frontier).astype(jnp.int32)


def measure_random_baseline(env, num_envs: int, rng: jax.Array) -> jax.Array:
    """Mean remaining-distance ratio of uniform random actions in [-1, 1] per band, [num_bands].

    Runs one episode per env (envs spread evenly over the bands) under random actions and averages
    `d_end / d_start` per band. Bands no env reached keep 1.0.
    """
    num_bands = env.num_bands
    reset_rng, act_rng = jax.random.split(rng)
    bands = jnp.arange(num_envs, dtype=jnp.int32) % num_bands
    state = jax.vmap(env.reset_on_band)(jax.random.split(reset_rng, num_envs), bands)
    max_steps = env.max_episode_steps

    def one_step(carry, key):
        state, ratio, finished = carry
        action = jax.random.uniform(key, (num_envs, env.action_size), minval=-1.0, maxval=1.0)
        state = jax.vmap(env.step)(state, action)
        ended = state.done.astype(bool) & ~finished
        ratio = jnp.where(ended, state.metrics["distance_ratio"], ratio)
        return (state, ratio, finished | ended), None

    init = (state, jnp.ones(num_envs), jnp.zeros(num_envs, bool))
    (_, ratio, finished), _ = jax.lax.scan(one_step, init, jax.random.split(act_rng, max_steps))
    counts = jax.ops.segment_sum(finished.astype(jnp.float32), bands, num_bands)
    sums = jax.ops.segment_sum(jnp.where(finished, ratio, 0.0), bands, num_bands)
    return jnp.where(counts > 0, sums / jnp.maximum(counts, 1.0), 1.0)


def next_band_velocity(band: jax.Array, walked: jax.Array, commanded: jax.Array, tile_size: float,
                       rng: jax.Array, *, num_bands: int) -> jax.Array:
    """legged_gym's velocity-tracking rule: up after walking over half a tile, down after walking
    less than half the commanded distance; a robot that passes the hardest band goes to a random one.
    """
    up = walked > tile_size / 2
    down = (walked < 0.5 * commanded) & ~up
    stepped = jnp.clip(band + up.astype(jnp.int32) - down.astype(jnp.int32), 0, num_bands - 1)
    random_band = jax.random.randint(rng, (), 0, num_bands)
    return jnp.where(up & (band == num_bands - 1), random_band, stepped).astype(jnp.int32)
