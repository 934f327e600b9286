"""Where a policy's base motion goes, and whether its critic sees the target.

    python scripts/gait_check.py --ckpt DIR [--terrain stones_everywhere] [--level 0] [--robots 32]
                                 [--distance 3] [--set KEY=VALUE] [--sampled [--std-scale K]]
                                 [--hide-pits] [--critic] [--symmetry] [--gaps] [--crossing]
                                 [--contacts] [--steps] [--curiosity]
                                 [--returns] [--stand-at-target]

One episode per robot, as `evaluate.py` runs them (deterministic policy, noise and physics
randomization on, pushes off), on one tile of `--terrain` (or flat ground, `flat`, to tell the gait
from the terrain); `--sampled` draws the actions from the policy's Gaussian as training does,
`--std-scale K` with a K times wider Gaussian (would more exploration cross the gaps?). Per control
step it takes the base's planar velocity v and the unit direction u to the target, and prints the
means over robots and steps of |v|, of v . u (the speed toward the target), of cos<v, u> ("Move in
Direction"), of 1(|v| < 0.2) ("slow", what "Don't wait" charges) and of the same on the 3-D base
velocity ("slow_3d", its charge with `rewards.dont_wait.planar=False`), the mean net displacement
toward the target, and the share of robots that end alive within the success radius (`reached`),
beside the share that were within it at some step and the mean distance left at the end (a robot
that reaches its target and walks on past it counts in the first, not in `reached`), when they
first got there and how far they were at each second, and the same split by the turn on the spot
that the target heading asks for on arrival (`by_turn`). A base that sways earns "Move in
Direction" without getting anywhere: then |v| and cos are high while v . u and the displacement
stay small.

`--hide-pits` replaces the height-scan entries over pits (more than 0.5 m, `tiles.PIT_THRESHOLD`,
below the scan's median) by the median before the policy sees them: a robot that stops at gaps
then walks on blind, and whether it falls there tells a rational fear of them from a shy one.

`--critic` also asks the value network, per window of time left in the episode: its mean value of
the observed states, the mean discounted return that followed them (the env's reward only, so the
value also holds the small RND reward), the explained variance 1 - Var(G - V) / Var(G), and its
mean value of the same states with the target moved straight ahead of the robot to each of
`--moved` metres. A critic that has learned the task values a near target above a far one,
most in the last seconds, where "Position Tracking" pays.

`--symmetry` asks how far the actor is from symmetric, per mirror of the augmentation: over the
episode's states s, the mean over joints of |mu(M s) - M mu(s)| / sigma, and, for an action a drawn
from the policy at s, the share of mirrored pairs (M s, M a) whose ratio pi(M a | M s) / pi(a | s)
lies outside PPO's clip range: the augmented samples reuse the originals' behaviour
log-probabilities, so this is their clip fraction before any update.

`--gaps` reports, per width of the first gap on the straight line from spawn to target, how many
robots had such a gap and the share that reached the target: does the policy cross only narrow ones?
`--crossing` splits the robots with a gap on that line into those that crossed it, fell before
crossing and stayed, with each group's mean return: does crossing pay, as the policy does it? If
it does not, a policy that stops at gaps is the rational answer to its rewards.

`--contacts` reports the terrain contacts of the feet and the knee spheres (and of the shank capsules
where `sim.shank_collision` is on, without the last figure): the share of robot-steps with one,
their depths, the share of them on a stone's side rather than its top (the contact normal more
than 60 degrees from vertical: a foot that missed a stone and leans on its wall), and the share
that no terrain can make (the sphere more than 1 mm from the surface's triangles). MJX's own
collider (`--set sim.sphere_heightfield=mjx`) makes such contacts by the edges of stones.

`--steps` reports the footsteps (`footstep_report`): duty factor, touchdowns per foot and second,
step length, swing apex and time, slip in stance, and how often a foot is down in a gap. A gait
whose steps are shorter than a gap puts a foot into it unless it places its feet.

`--curiosity` reports the RND reward the checkpoint's own networks would add in training
(`curiosity_report`), beside the env's reward per step: is the novelty of a gap's edge worth
anything next to what a fall costs? With `--gaps` or `--crossing` also near the first gap (from
`GAP_APPROACH` before it to `CROSSED_MARGIN` past it) and elsewhere; always within the success
radius, slow (< 0.2 m/s) or moving, and outside it: does novelty pay a robot to walk on past its
target rather than stop there?

`--returns` reports each reward term's sum over the episode (`returns_report`), over all robots,
those that reached the target and the rest. `--stand-at-target` zeroes a robot's actions (its
joints held at the default pose) from the step after it first gets within the success radius.
The two runs share their seeds, so they are the same episodes up to each robot's arrival: does
standing from there earn more than what the policy does? The default pose at once is an abrupt
stop, though: on flat ground half of the Stones-2Rows specialist's robots, arriving at ~0.6 m/s,
fell from it (results/s2_pace_cpu.md), so it says more of a policy that arrives slowly.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import bench  # noqa: E402
import envs  # noqa: E402
import evaluate  # noqa: E402
from agents import augment, networks  # noqa: E402
from envs import anymal_d, hfield_contacts, navigation  # noqa: E402
from terrains import scan as terrain_scan  # noqa: E402
from terrains import tiles  # noqa: E402

TIME_LEFT_WINDOWS = ((4.0, np.inf), (2.0, 4.0), (0.0, 2.0))  # s; "Position Tracking" pays in the last 2


def _block(layout, name: str) -> slice:
    start = 0
    for block, size in layout:
        if block == name:
            return slice(start, start + size)
        start += size
    raise ValueError(f"no observation block {name!r} in {[b for b, _ in layout]}")


def hide_pits(obs: jax.Array, scan: slice) -> jax.Array:
    """[B, O] observations with the height-scan block's pit entries set to the block's median.

    The scan holds base height minus terrain height, so an entry lies over a pit when it exceeds
    the median (the base over the stones) by more than the depth of `tiles.PIT_THRESHOLD`."""
    heights = obs[:, scan]
    median = jnp.median(heights, axis=-1, keepdims=True)
    pit = heights > median - tiles.PIT_THRESHOLD
    return obs.at[:, scan].set(jnp.where(pit, median, heights))


def first_gap(hmap, start: np.ndarray, target: np.ndarray, step: float = 0.01):
    """The first pit run (`tiles.PIT_THRESHOLD`) on the straight line from each `start` [B, 2] to
    its `target` [B, 2], sampled every `step`: its near edge's distance from `start` [B] and its
    width [B] (m); width 0 (and near edge inf) where the line crosses none."""
    length = np.linalg.norm(target - start, axis=-1)
    ticks = np.arange(0.0, length.max() + step, step)
    points = start[:, None] + (target - start)[:, None] * (ticks / length[:, None])[..., None]
    pit = (np.asarray(terrain_scan.height_at(hmap, jnp.asarray(points, jnp.float32)))
           < tiles.PIT_THRESHOLD) & (ticks[None] <= length[:, None])
    first = np.argmax(pit, axis=1)
    after = np.where(np.arange(len(ticks))[None] >= first[:, None], ~pit, False)
    end = np.where(after.any(axis=1), np.argmax(after, axis=1), len(ticks))
    found = pit.any(axis=1)
    return np.where(found, first * step, np.inf), np.where(found, (end - first) * step, 0.0)


# The base this far (m) past a gap's far edge has its hind hips (HAA joints 0.304 m behind it) past
# the edge too, so its hind feet are over the gap or beyond.
CROSSED_MARGIN = 0.3
GAP_APPROACH = 0.5  # m: the base this far before a gap's near edge counts as approaching it


def crossing_report(along: np.ndarray, acting: np.ndarray, fell: np.ndarray, reached: np.ndarray,
                    far_edge: np.ndarray, rewards: np.ndarray, discount: float) -> dict:
    """Does crossing the first gap pay, as this policy does it? The robots whose line to the target
    crosses a gap, in three groups: `crossed` (the base got `CROSSED_MARGIN` past the gap's far
    edge), `fell_before_crossing` and `stayed` (alive at the end, not across); per group the
    robots, the mean return of the episode (its env rewards summed, falls' penalty included) and
    discounted from its start, and the share that reached the target.

    `along` [T, B]: the base's distance from its spawn toward the target at each step; `acting`
    [T, B] the steps of the first episode; `fell`, `reached` [B]; `far_edge` [B] the first gap's
    far edge's distance from the spawn (inf where there is none); `rewards` [T, B].
    """
    has_gap = np.isfinite(far_edge)
    crossed = np.any(acting & (along > far_edge[None] + CROSSED_MARGIN), axis=0) & has_gap
    groups = {"crossed": crossed, "fell_before_crossing": has_gap & ~crossed & fell,
              "stayed": has_gap & ~crossed & ~fell}
    summed = np.sum(np.where(acting, rewards, 0.0), axis=0)
    discounted = discounted_returns(rewards, acting, discount)[0]
    report = {}
    for name, mine in groups.items():
        report[name] = {"robots": int(mine.sum()),
                        "return": float(summed[mine].mean()) if mine.any() else None,
                        "discounted_return": float(discounted[mine].mean()) if mine.any() else None,
                        "reached": float(reached[mine].mean()) if mine.any() else None}
    return report


def last_steps(mask: np.ndarray) -> np.ndarray:
    """[B] each robot's last step of a first-episode mask [T, B] (its steps form a prefix; 0 if
    it has none)."""
    return np.maximum(mask.sum(axis=0) - 1, 0)


def returns_report(sums: dict, acting: np.ndarray, reached: np.ndarray) -> dict:
    """Each reward term's sum over the first episode, mean over all robots, over those that
    reached the target and over the rest, and the total (`return`).

    `sums` {term: [T, B]} the env's running sums of each term in the episode (`sum/TERM`);
    `acting` [T, B] the first episode's steps; `reached` [B]. A robot's sums are read at its last
    acting step: the scan stops one step before the time-out, so a survivor's last step is left out
    (one control step of each term).
    """
    last = last_steps(acting)
    robots = np.arange(acting.shape[1])
    per_robot = {name: value[last, robots] for name, value in sums.items()}
    per_robot["return"] = sum(per_robot.values())
    groups = {"all": np.ones_like(reached, bool), "reached": reached, "not_reached": ~reached}
    return {group: {"robots": int(mine.sum()),
                    **{name: float(value[mine].mean()) if mine.any() else None
                       for name, value in per_robot.items()}}
            for group, mine in groups.items()}


def last_live_positions(xy: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """[B, 2] each robot's base position at its first episode's last live step (`xy` [T, B, 2],
    `alive` [T, B])."""
    return xy[last_steps(alive), np.arange(xy.shape[1])]


def target_report(xy: np.ndarray, alive: np.ndarray, target: np.ndarray, radius: float,
                  dt: float):
    """Whether each robot ends at its target, whether it was there at some step before, and when.

    `xy` [T, B, 2] base positions after each control step of `dt` seconds, `alive` [T, B] the
    first episode's live steps, `target` [B, 2]. Returns ([B] reached: alive within `radius` at
    its last live step, [T, B] within: live steps within `radius`, a dict of means: "reached",
    "within_radius_at_some_step", "final_distance_m", "first_within_s" (over the robots that got
    there), "distance_by_second_m" (over the live robots at the end of each whole second)). A
    robot within the radius at some step that does not end there walked on past its target; the
    distance by second tells one that walks straight on from one that wanders and comes back.
    """
    final_distance = np.linalg.norm(last_live_positions(xy, alive) - target, axis=-1)
    reached = alive[-1] & (final_distance < radius)
    distance = np.linalg.norm(xy - target[None], axis=-1)
    within = (distance < radius) & alive.astype(bool)
    got_there = within.any(axis=0)
    first_within = (np.argmax(within, axis=0) + 1) * dt
    per_second = int(round(1.0 / dt))
    by_second = [float(np.sum(distance[t] * alive[t]) / max(np.sum(alive[t]), 1))
                 for t in range(per_second - 1, xy.shape[0], per_second)]
    return reached, within, {
        "reached": float(np.mean(reached)),
        "within_radius_at_some_step": float(np.mean(got_there)),
        "final_distance_m": float(np.mean(final_distance)),
        "first_within_s": float(np.mean(first_within[got_there])) if got_there.any() else None,
        "distance_by_second_m": by_second}


# rad, |target heading - yaw| on arrival: 3603's arrivals on flat ground all came within 60 degrees.
TURN_BINS = (0.0, np.pi / 12, np.pi / 6, np.pi / 3, np.pi + 1e-6)


def turn_report(xy: np.ndarray, alive: np.ndarray, target: np.ndarray, heading_error: np.ndarray,
                radius: float, dt: float) -> dict:
    """`target_report`'s means for the robots that got within `radius` of their target, per bin
    of the turn on the spot that the target heading then asks for.

    `heading_error` [T, B] the target heading minus the base yaw (rad, wrapped) after each step;
    the robots are binned by its size at their first live step within the radius (`TURN_BINS`),
    and each bin also gets its mean |heading error| at the last live step. If the turn drags
    robots off their targets, fewer of them stay the larger the turn.
    """
    _, within, _ = target_report(xy, alive, target, radius, dt)
    arrived = within.any(axis=0)
    robots = np.arange(xy.shape[1])
    turn = np.abs(heading_error[np.argmax(within, axis=0), robots])
    final_turn = np.abs(heading_error[last_steps(alive), robots])
    report = {"never_within": int((~arrived).sum())}
    for low, high in zip(TURN_BINS[:-1], TURN_BINS[1:]):
        mine = arrived & (turn >= low) & (turn < high)
        name = f"{np.degrees(low):.0f}-{np.degrees(min(high, np.pi)):.0f} deg"
        if not mine.any():
            report[name] = {"robots": 0}
            continue
        _, _, means = target_report(xy[:, mine], alive[:, mine], target[mine], radius, dt)
        report[name] = {"robots": int(mine.sum()), **means,
                        "final_heading_error_rad": float(final_turn[mine].mean())}
    return report


def curiosity_report(intrinsic: np.ndarray, rewards: np.ndarray, acting: np.ndarray,
                     fell_now: np.ndarray, near_gap: np.ndarray | None = None,
                     splits: dict[str, np.ndarray] | None = None) -> dict:
    """The RND reward per control step beside the env's, over the steps of the first episodes.

    `intrinsic`, `rewards` [T, B]: what training would add (`Trainer.intrinsic_reward`) and
    the env's reward; `acting` [T, B] the first episode's steps; `fell_now` [T, B] the steps that
    ended in a fall (their env reward, the termination penalty, is left out of its spread);
    `near_gap` [T, B] optional steps by the first gap; `splits` {name: [T, B] mask} optional
    further sets of steps, each reported as `intrinsic_<name>`. Means, stds and the 90th
    percentile; `std_ratio` is the RND reward's std over the env reward's.
    """
    def stats(x, mask):
        x = x[mask]
        if x.size == 0:
            return None
        return {"mean": float(x.mean()), "std": float(x.std()), "p90": float(np.quantile(x, 0.9)),
                "steps": int(x.size)}

    acting = acting.astype(bool)
    report = {"intrinsic_per_step": stats(intrinsic, acting),
              "extrinsic_per_step_without_falls": stats(rewards, acting & ~fell_now.astype(bool))}
    extrinsic = report["extrinsic_per_step_without_falls"]
    report["std_ratio"] = (report["intrinsic_per_step"]["std"] / extrinsic["std"]
                           if extrinsic and extrinsic["std"] > 0 else None)
    if near_gap is not None:
        near_gap = near_gap.astype(bool)
        report["intrinsic_near_first_gap"] = stats(intrinsic, acting & near_gap)
        report["intrinsic_elsewhere"] = stats(intrinsic, acting & ~near_gap)
    for name, mask in (splits or {}).items():
        report[f"intrinsic_{name}"] = stats(intrinsic, acting & mask.astype(bool))
    return report


def gap_report(widths: np.ndarray, reached: np.ndarray, edges=(0.04, 0.08, 0.12)) -> dict:
    """Robots and the share that reached the target per first-gap width bin (m)."""
    bins = np.digitize(widths, edges)
    names = [f"<{edges[0]}"] + [f"{a}-{b}" for a, b in zip(edges, edges[1:])] + [f">={edges[-1]}"]
    return {name: {"robots": int(np.sum(bins == i)),
                   "reached": float(reached[bins == i].mean()) if np.any(bins == i) else None}
            for i, name in enumerate(names)}


def discounted_returns(rewards: np.ndarray, acting: np.ndarray, discount: float) -> np.ndarray:
    """[T, B] discounted sum of each robot's rewards from step t to its episode's end; `acting`
    [T, B] marks the steps of its first episode (the reward of the step that ended it included)."""
    returns = np.zeros_like(rewards)
    following = np.zeros(rewards.shape[1], rewards.dtype)
    for t in range(rewards.shape[0] - 1, -1, -1):
        following = np.where(acting[t], rewards[t] + discount * following, 0.0)
        returns[t] = following
    return returns


def critic_report(trainer, training, layout, obs, rewards, acting, discount, moved) -> list[dict]:
    """Rows per window of time left: value, return, explained variance, values at moved targets.

    obs [T, B, O] (what the policy acted on), rewards and acting [T, B]."""
    value = jax.jit(lambda o: trainer.networks.value_network.apply(
        training.normalizer, training.value_params, o))
    returns = discounted_returns(rewards, acting, discount)
    time_left = obs[..., _block(layout, "time_left")][..., 0]
    target = _block(layout, "target_pos")
    values = np.asarray(value(obs))
    at_distance = {}
    for d in moved:
        shifted = obs.copy()
        shifted[..., target] = np.array([d, 0.0], obs.dtype)
        at_distance[d] = np.asarray(value(shifted))
    rows = []
    for low, high in TIME_LEFT_WINDOWS:
        mask = acting & (time_left >= low) & (time_left < high)
        if not mask.any():
            continue
        v, g = values[mask], returns[mask]
        rows.append({"time_left_s": f"{low:g}-{high:g}", "steps": int(mask.sum()),
                     "value": float(v.mean()), "return": float(g.mean()),
                     "explained_variance": float(1.0 - np.var(g - v) / max(np.var(g), 1e-12)),
                     **{f"value_target_{d:g}m_ahead": float(at_distance[d][mask].mean())
                        for d in moved}})
    return rows


def symmetry_report(trainer, training, env, obs, rng, clip_epsilon: float) -> dict:
    """{mirror: {"mean_asymmetry_in_std", "clipped_before_update"}} over the states obs [N, O]."""
    dist = trainer.networks.parametric_action_distribution
    logits_of = lambda o: trainer.networks.policy_network.apply(  # noqa: E731
        training.normalizer, training.policy_params, o)

    @jax.jit
    def per_mirror(obs, rng):
        logits = logits_of(obs)  # (mean, std), each [N, A]
        loc, std = logits
        action = dist.sample_no_postprocessing(logits, rng)
        rows = {}
        for kind in augment.MIRRORS:
            mirrored_logits = logits_of(env.mirror_observation(obs, kind))
            asymmetry = jnp.abs(mirrored_logits[0] - env.mirror_action(loc, kind)) / std
            log_ratio = (dist.log_prob(mirrored_logits, env.mirror_action(action, kind))
                         - dist.log_prob(logits, action))
            rows[kind] = {"mean_asymmetry_in_std": jnp.mean(asymmetry),
                          "clipped_before_update": jnp.mean(
                              jnp.abs(jnp.exp(log_ratio) - 1.0) > clip_epsilon)}
        return rows

    return jax.tree_util.tree_map(float, jax.device_get(per_mirror(obs, rng)))


def clearance(hmap, centres: jax.Array, radius: float) -> jax.Array:
    """[...] m: the gap between spheres of `radius` at `centres` [..., 3] and the terrain's surface
    (MuJoCo's two triangles a cell, as `terrains.scan.height_at` takes them) over the cells under
    their disk; < 0 where they penetrate it, -radius where the centre is under it.

    The distance is the sphere collider's (`envs.hfield_contacts`), to the closest point of any
    triangle, not the height under the sphere: the 2 cm cell between a stone and a pit is a wall
    1 m high, and a foot that leans on it from beside touches it with a horizontal normal while
    the heights under its disk, wherever sampled, stay far below it."""
    shape = centres.shape[:-1]
    centres = centres.reshape(-1, 3)
    nrow, ncol = hmap.heights.shape
    cells = int(np.ceil(2 * radius / hmap.resolution)) + 1  # per axis, enough for any centre
    ticks = jnp.arange(cells)
    first = jnp.floor((centres[:, :2] - radius - hmap.origin) / hmap.resolution).astype(jnp.int32)
    col = jnp.clip(first[:, 0, None, None] + ticks[None, None, :], 0, ncol - 2)  # [N, 1, cells]
    row = jnp.clip(first[:, 1, None, None] + ticks[None, :, None], 0, nrow - 2)  # [N, cells, 1]
    col, row = jnp.broadcast_arrays(col, row)
    col, row = col.reshape(col.shape[0], -1), row.reshape(row.shape[0], -1)  # [N, cells^2]

    def vertex(dc, dr):
        return jnp.stack([hmap.origin[0] + (col + dc) * hmap.resolution,
                          hmap.origin[1] + (row + dr) * hmap.resolution,
                          hmap.heights[row + dr, col + dc]], axis=-1)

    triangles = hfield_contacts.cell_triangles(vertex)  # [N, 2 cells^2, 3, 3]
    closest = jax.vmap(hfield_contacts.closest_point_on_triangle)(
        centres, triangles[:, :, 0], triangles[:, :, 1], triangles[:, :, 2])
    distance = jnp.min(jnp.linalg.norm(closest - centres[:, None], axis=-1), axis=-1)
    buried = centres[:, 2] < terrain_scan.height_at(hmap, centres[:, :2])
    return jnp.where(buried, -radius, distance - radius).reshape(shape)


def unreachable(hmap, centres: np.ndarray, radius: float, chunk: int = 4096) -> np.ndarray:
    """[N] bool: which of N spheres of `radius` at `centres` [N, 3] no terrain can touch (their
    `clearance` > 1 mm), `chunk` spheres at a time (one compile)."""
    gap = jax.jit(lambda c: clearance(hmap, c, radius))
    centres = np.asarray(centres, np.float32)
    padded = np.concatenate([centres, np.zeros((-len(centres) % chunk, 3), np.float32)])
    gaps = [np.asarray(gap(jnp.asarray(padded[i:i + chunk]))) for i in range(0, len(padded), chunk)]
    return (np.concatenate(gaps)[:len(centres)] if gaps else np.zeros(0)) > 1e-3


# A foot's reach (m) in `gap_depth`: the terrain this close to it, horizontally, is the stone it
# dropped from; and how deep (m) below that stone's top a foot over a pit is in the gap.
GAP_REACH = 0.1
IN_GAP_DEPTH = 0.05


def gap_depth(hmap, centres: jax.Array, reach: float = GAP_REACH) -> jax.Array:
    """[...] m: how far spheres at `centres` [..., 3] are below the highest terrain within `reach`
    of them (sampled every 2 cm) where the terrain under their centre is a pit
    (`tiles.PIT_THRESHOLD`); 0 elsewhere. A foot that dropped into a gap has a depth of several cm,
    one stepping over a gap above the stones' level none."""
    ticks = np.arange(-reach, reach + 1e-9, 0.02)
    offsets = jnp.asarray(np.stack(np.meshgrid(ticks, ticks), axis=-1).reshape(-1, 2), jnp.float32)
    top = jnp.max(terrain_scan.height_at(hmap, centres[..., None, :2] + offsets), axis=-1)
    over_pit = terrain_scan.height_at(hmap, centres[..., :2]) < tiles.PIT_THRESHOLD
    return jnp.where(over_pit, jnp.maximum(top - centres[..., 2], 0.0), 0.0)


# A foot is in stance while its sphere is this close to the terrain (`clearance`): MJX's soft contacts
# let a loaded foot sink a few mm, and a foot lifted more than 1 cm carries no weight.
STANCE_CLEARANCE = 0.01  # m


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """[(start, stop)] of the runs of True in a 1-D bool array."""
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def footstep_report(feet_xyz: np.ndarray, feet_clearance: np.ndarray, feet_gap_depth: np.ndarray,
                    alive: np.ndarray, dt: float) -> dict:
    """The gait's footsteps, over all feet and robots.

    Args:
      feet_xyz: [T, B, 4, 3] foot sphere centres, world frame, m.
      feet_clearance: [T, B, 4] `clearance` of the feet, m.
      feet_gap_depth: [T, B, 4] `gap_depth` of the feet, m.
      alive: [T, B] bool, the state still in the robot's first episode (False from the step that
        ended it on: `env.step` has reset it there).
      dt: control step, s.

    Returns the duty factor (share of alive foot-steps in stance) and the touchdowns per foot and
    second; and, over the complete swings (stance before and after, robot alive throughout), the
    median and 90th percentile of the step length (horizontal distance from lift-off to touchdown),
    of the apex (highest foot centre above its height at lift-off) and of the swing time; and the
    mean horizontal foot speed in stance (slip); and the share of alive foot-steps, and of alive
    robot-steps, with a foot in a gap (`gap_depth` > `IN_GAP_DEPTH`).
    """
    stance = feet_clearance < STANCE_CLEARANCE
    in_gap = feet_gap_depth > IN_GAP_DEPTH
    alive_feet = np.broadcast_to(alive[..., None], stance.shape)
    speed = np.linalg.norm(np.diff(feet_xyz[..., :2], axis=0), axis=-1) / dt  # [T-1, B, 4]
    slipping = stance[1:] & stance[:-1] & alive_feet[1:]
    lengths, apexes, swing_times, touchdowns = [], [], [], 0
    for b in range(stance.shape[1]):
        steps = int(alive[:, b].sum())  # the first episode's steps come first
        for f in range(stance.shape[2]):
            for start, stop in _runs(~stance[:steps, b, f]):
                if start == 0 or stop == steps:  # the swing began before or ends after the record
                    continue
                touchdowns += 1
                lift, land = feet_xyz[start - 1, b, f], feet_xyz[stop, b, f]
                lengths.append(np.linalg.norm(land[:2] - lift[:2]))
                apexes.append(np.max(feet_xyz[start:stop, b, f, 2]) - lift[2])
                swing_times.append((stop - start) * dt)

    def quantiles(values):
        return [float(q) for q in np.percentile(values, [50, 90])] if values else []

    return {"duty_factor": float(stance[alive_feet].mean()),
            "touchdowns_per_foot_second": float(touchdowns / max(alive_feet.sum() * dt, 1e-9)),
            "swings": touchdowns,
            "step_length_m_p50_p90": quantiles(lengths),
            "apex_m_p50_p90": quantiles(apexes),
            "swing_s_p50_p90": quantiles(swing_times),
            "stance_slip_m_per_s": float(speed[slipping].mean()) if slipping.any() else 0.0,
            "foot_steps_in_gap": float(in_gap[alive_feet].mean()),
            "robot_steps_with_a_foot_in_gap": float(in_gap.any(-1)[alive].mean())}


def sphere_ids(model) -> dict:
    """Geom ids [4] of the feet and of the knee spheres, by class name."""
    return {name: np.array([model.geom(g).id for g in geoms])
            for name, geoms in (("feet", anymal_d.FOOT_GEOMS), ("knees", anymal_d.KNEE_GEOMS))}


def _touching_report(mine, alive, dist, on_wall) -> dict:
    depths = -dist[mine]
    return {"robot_steps_touching": float(mine.any(-1).sum() / max(alive.sum(), 1)),
            "contacts": int(mine.sum()),
            "depth_m_p1_p50_p99": ([float(q) for q in np.percentile(depths, [1, 50, 99])]
                                   if depths.size else []),
            "on_walls": float(on_wall[mine].mean()) if mine.any() else 0.0}


# A contact whose normal's upward component is below this (more than 60 degrees from vertical) is
# on a wall: a stone's side, not its top.
WALL_NORMAL_Z = 0.5


def contact_report(env, rows) -> dict:
    """Per sphere class (feet, knees): share of alive robot-steps touching the terrain, the depths
    (percentiles 1, 50, 99), the share of contacts on a wall (`WALL_NORMAL_Z`) and the share that
    `unreachable` says no terrain can make; the same but the last for the shank capsules where
    they collide (`sim.shank_collision`)."""
    model, report = env.mj_model, {}
    alive = np.asarray(rows["acting"])
    dist = np.asarray(rows["contact_dist"])  # [T, B, C]
    contact_geom = np.asarray(rows["contact_geom"])  # [T, B, C]: the contact's robot geom
    on_wall = np.asarray(rows["contact_normal_z"]) < WALL_NORMAL_Z  # [T, B, C]
    touching = (dist < 0) & alive[..., None]
    shanks = np.array([model.geom(g).id for g in anymal_d.SHANK_GEOMS])
    if np.all(model.geom_contype[shanks]):
        report["shanks"] = _touching_report(touching & np.isin(contact_geom, shanks), alive, dist,
                                            on_wall)
    for name, ids in sphere_ids(model).items():
        mine = touching & np.isin(contact_geom, ids)
        leg = np.zeros(model.ngeom, int)
        leg[ids] = np.arange(len(ids))
        centres = np.take_along_axis(np.asarray(rows["sphere_xpos"][name]),  # [T, B, C, 3]
                                     leg[contact_geom][..., None], axis=2)[mine]
        radius = float(model.geom_size[ids[0], 0])
        none = unreachable(env.hmap, centres, radius)
        report[name] = {**_touching_report(mine, alive, dist, on_wall),
                        "unreachable": float(none.mean()) if mine.any() else 0.0}
    return report


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    evaluate.add_readout_arguments(parser, robots=32, distance=3.0, seed=0)
    parser.add_argument("--sampled", action="store_true", help="sample actions as in training")
    parser.add_argument("--std-scale", type=float, default=1.0,
                        help="with --sampled: the actor's action std times this (more exploration)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="env config override, e.g. sim.knee_collision=True (repeatable)")
    parser.add_argument("--hide-pits", action="store_true",
                        help="show the policy flat ground where the scan sees pits")
    parser.add_argument("--critic", action="store_true", help="also report the value network")
    parser.add_argument("--symmetry", action="store_true", help="also report the actor's asymmetry")
    parser.add_argument("--gaps", action="store_true",
                        help="also report the first gap on each robot's line to its target")
    parser.add_argument("--crossing", action="store_true",
                        help="also report the returns of the robots that crossed the first gap, "
                             "fell before it or stayed")
    parser.add_argument("--contacts", action="store_true",
                        help="also report the feet's, knees' (and shanks') terrain contacts")
    parser.add_argument("--steps", action="store_true",
                        help="also report the footsteps: duty factor, step length, apex, slip")
    parser.add_argument("--curiosity", action="store_true",
                        help="also report the RND reward training would add, beside the env's")
    parser.add_argument("--returns", action="store_true",
                        help="also report each reward term's sum over the episode")
    parser.add_argument("--stand-at-target", action="store_true",
                        help="zero actions (the default pose) once a robot has got within the "
                             "success radius: does standing there pay more than the policy?")
    parser.add_argument("--moved", type=float, nargs="+", default=[0.0, 0.5, 1.0, 2.0, 4.0],
                        help="target distances (m, straight ahead) the critic is asked about")
    args = parser.parse_args(argv)
    config, trainer, training = evaluate.load_training(args.ckpt)
    if args.std_scale != 1.0:
        if not args.sampled:
            parser.error("--std-scale needs --sampled")
        training = training.replace(
            policy_params=networks.scale_action_std(training.policy_params, args.std_scale))
    act = trainer.policy(training, deterministic=not args.sampled)
    try:
        env_config = bench.apply_overrides(evaluate.eval_env_config(
            config, args.terrain, [args.level], args.distance, num_terrains=2), args.set)
    except ValueError as error:
        parser.error(str(error))
    env = envs.make(config.env_name, env_config)

    scan = _block(env.layout, "height_scan")
    spheres = sphere_ids(env.mj_model)
    foot_sites = np.array([env.mj_model.site(n).id for n in anymal_d.FOOT_SITES])

    @jax.jit
    def episode(keys):
        state = jax.vmap(env.reset_on_band, in_axes=(0, None))(keys, jnp.int32(0))
        # The rewards are training's at the checkpoint's iteration (terms that switch off after
        # some iterations, e.g. a specialist's "Move in Direction", stay off).
        state.info["iteration"] = jnp.full_like(state.info["iteration"], training.iteration)
        start = state.pipeline_state.qpos[:, :2]

        def one_step(carry, key):
            state, alive = carry
            seen = state.obs  # what RND reads in training, pits shown or not
            obs = hide_pits(state.obs, scan) if args.hide_pits else state.obs
            action = act(obs, key)
            if args.stand_at_target:
                action = jnp.where(state.info["arrived"][:, None], 0.0, action)
            state = jax.vmap(env.step)(state, action)
            acting, alive = alive, alive & (state.done == 0)
            v = state.pipeline_state.qvel[:, :2]
            to_target = state.info["target_pos"] - state.pipeline_state.qpos[:, :2]
            u = to_target / (jnp.linalg.norm(to_target, axis=-1, keepdims=True) + 1e-6)
            speed = jnp.linalg.norm(v, axis=-1)
            row = {"speed": speed, "toward": jnp.sum(v * u, axis=-1),
                   "cos": jnp.sum(v * u, axis=-1) / (speed + 1e-6),
                   "slow": (speed < 0.2).astype(jnp.float32),
                   "slow_3d": (jnp.linalg.norm(state.pipeline_state.qvel[:, :3], axis=-1) < 0.2
                               ).astype(jnp.float32),
                   "xy": state.pipeline_state.qpos[:, :2], "alive": alive,
                   "heading_error": navigation.wrap_angle(
                       state.info["target_heading"]
                       - jax.vmap(navigation.yaw_of)(state.pipeline_state.qpos[:, 3:7])),
                   "obs": obs, "reward": state.reward, "acting": acting}
            if args.contacts:
                contact = state.pipeline_state._impl.contact
                row.update(contact_dist=contact.dist, contact_geom=contact.geom[..., 1],
                           contact_normal_z=contact.frame[..., 0, 2],
                           sphere_xpos={k: state.pipeline_state.geom_xpos[:, v]
                                        for k, v in spheres.items()})
            if args.returns:
                row["sums"] = {k[len("sum/"):]: v for k, v in state.metrics.items()
                               if k.startswith("sum/")}
            if args.curiosity:
                row.update(seen=seen, action=action, fell_now=state.metrics["fell"] > 0)
            if args.steps:
                feet = state.pipeline_state.site_xpos[:, foot_sites]
                row.update(feet_xyz=feet,
                           feet_clearance=clearance(env.hmap, feet, anymal_d.FOOT_RADIUS),
                           feet_gap_depth=gap_depth(env.hmap, feet))
            return (state, alive), row

        target = state.info["target_pos"]
        action_keys = jax.random.split(jax.random.fold_in(keys[0], 1), env.max_episode_steps - 1)
        _, rows = jax.lax.scan(one_step, (state, jnp.ones(keys.shape[0], bool)), action_keys)
        return rows, start, target

    rows, start, target = jax.device_get(episode(jax.random.split(jax.random.PRNGKey(args.seed),
                                                                  args.robots)))
    alive = rows["alive"]
    means = {k: float(np.sum(rows[k] * alive) / np.sum(alive)) for k in ("speed", "toward", "cos",
                                                                         "slow", "slow_3d")}
    end = last_live_positions(rows["xy"], alive)
    direction = (target - start) / np.linalg.norm(target - start, axis=-1, keepdims=True)
    means["displacement_toward_m"] = float(np.mean(np.sum((end - start) * direction, axis=-1)))
    means["path_length_m"] = float(np.mean(np.sum(rows["speed"] * alive, axis=0) * env.dt))
    means["seconds_alive"] = float(np.mean(alive.sum(axis=0) * env.dt))
    means["fell"] = float(np.mean(~alive[-1]))
    reached, within, arrival = target_report(rows["xy"], alive, target,
                                             float(env_config.task.success_radius), env.dt)
    means.update(arrival)
    means["by_turn"] = turn_report(rows["xy"], alive, target, rows["heading_error"],
                                   float(env_config.task.success_radius), env.dt)
    report = {"terrain": args.terrain, "set": args.set, "level": args.level,
              "distance": args.distance, "sampled": args.sampled, "std_scale": args.std_scale,
              "hide_pits": args.hide_pits, "stand_at_target": args.stand_at_target, **means}
    if args.critic:
        report["critic"] = critic_report(trainer, training, env.layout, np.asarray(rows["obs"]),
                                         np.asarray(rows["reward"]), np.asarray(rows["acting"]),
                                         float(config.ppo.discount), args.moved)
    if args.symmetry:
        acting = np.asarray(rows["acting"])
        report["symmetry"] = symmetry_report(trainer, training, env, np.asarray(rows["obs"])[acting],
                                             jax.random.PRNGKey(args.seed + 1),
                                             float(config.ppo.clip_epsilon))
    if args.contacts:
        report["contacts"] = contact_report(env, rows)
    if args.steps:
        report["footsteps"] = footstep_report(np.asarray(rows["feet_xyz"]),
                                              np.asarray(rows["feet_clearance"]),
                                              np.asarray(rows["feet_gap_depth"]),
                                              np.asarray(rows["alive"]), env.dt)
    if args.gaps or args.crossing:
        near, width = first_gap(env.hmap, start, target)
        along = np.sum((rows["xy"] - start[None]) * direction[None], axis=-1)
    if args.curiosity:
        intrinsic = np.asarray(jax.jit(trainer.intrinsic_reward)(training, rows["seen"],
                                                                 rows["action"]))
        near_gap = None
        if args.gaps or args.crossing:
            near_gap = ((along > (near - GAP_APPROACH)[None])
                        & (along < (near + width + CROSSED_MARGIN)[None]))
        slow = np.asarray(rows["slow"]).astype(bool)
        report["curiosity"] = curiosity_report(
            intrinsic, np.asarray(rows["reward"]), np.asarray(rows["acting"]),
            np.asarray(rows["fell_now"]), near_gap,
            splits={"within_radius_slow": within & slow, "within_radius_moving": within & ~slow,
                    "outside_radius": ~within})
    if args.gaps:
        report["first_gap_width_m"] = gap_report(width, reached)
    if args.crossing:
        report["first_gap_crossing"] = crossing_report(
            along, np.asarray(rows["acting"]), ~alive[-1], reached, near + width,
            np.asarray(rows["reward"]), float(config.ppo.discount))
    if args.returns:
        report["returns"] = returns_report(rows["sums"], np.asarray(rows["acting"]), reached)
    print(json.dumps(report, indent=1))
    return report


if __name__ == "__main__":
    main()
