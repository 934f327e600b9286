"""Evaluate trained policies like the paper: success vs level, vs distance, the transfer matrix,
waypoint following and push recovery.

    python evaluate.py --ckpt DIR --terrain stones_everywhere --levels 0-9 --distance 6 --trials 1000
    python evaluate.py --ckpt DIR --terrain stones_everywhere --level 9 --distances 1,2,3,4,5,6
    python evaluate.py --ckpt DIR1 DIR2 ... --levels 0-9 --distance 6   (one curve each)
    python evaluate.py --transfer --ckpts se=DIR s2=DIR bb=DIR sb=DIR [--trials 200]
    python evaluate.py --transfer --ckpts a=DIR --variants tiny --distance 1 --trials 2 --terrains 1
    python evaluate.py --ckpt DIR --waypoints --level 9 [--count 6 --radius 2 --segment-time 4]
    python evaluate.py --ckpt DIR --push --level 5 --distance 6 [--forces 0,25,50,75,100,150]

Success: the robot does not fall (base touching the terrain, base below the stones) and ends
its episode within `success_radius` (0.5 m, the training config's) of a target `distance` metres from
its spawn point, in a random direction on Stones-Everywhere and along the course on the other
terrains. Episodes last the training's longest episode, stretched in proportion when the distance
exceeds the training's farthest target (6 m on Stones-Everywhere: 7 s x 6 / 4.9 = 8.6 s). A sweep
over distances (`--distances`, Fig. 8) runs every distance on one env and one compile: the tiles
of the farthest, the same spawns at each distance, each robot's target and episode its own.
Beside success, the level tests and the matrix report `arrived_by_level`: the robots that came
within the radius at some step, alive, whether or not they stayed. The gap between the two is the
share that crossed and then walked on (or fell): a policy that cannot hold at its target.

Each level is tested on `--terrains` randomized tiles (10 by default, so 100 terrains over 10 levels)
with `--trials` robots per level (1000 by default, spread evenly over its tiles), all levels in one
heightfield and one batch. The policy acts deterministically (the Gaussian's mean); observation noise
and the physical randomization of training stay on, pushes are off. Writes a JSON and a PNG.

Several `--ckpt` directories give one curve each, every checkpoint tested as its own run trained
it; checkpoints of one run share the test and its compile.

The transfer matrix (the paper's Fig. 10): for each policy and terrain type, the highest level whose
success rate over 3.5 m (`--distance`) is at least 80 %; -1 ("<0") when even level 0 is below 80 %.
Every policy meets the same test on a terrain, set up from the config trained on it
(`configs.for_terrain`: its episode length, spawn and target headings, randomization), so all share
one compile per terrain. `--variants tiny` sets those tests up from the tiny configs instead (1.4 s
episodes at 1.5 m, stretched with the distance): a quick matrix on a CPU, not the paper's.

Waypoint following (Fig. 5): courses of target positions and headings around the spawn point
(`follow_waypoints`); the fraction of waypoints reached, of courses completed, falls, and a top view
of a few robots' paths. Push recovery (Fig. 6): the success rate over a distance when, once per
episode, a horizontal force acts on all four feet for 0.4 s (`push_recovery`), per force.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import datetime
import json
import math
import pathlib
import time
import types
from typing import Any, Callable

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
from ml_collections import config_dict  # noqa: E402

import configs  # noqa: E402
import envs  # noqa: E402
from agents import checkpoint, runner  # noqa: E402
from agents.ppo import Trainer  # noqa: E402
from configs import common  # noqa: E402
from envs import navigation  # noqa: E402
from terrains import tiles  # noqa: E402

DISTANCE = 6.0  # m, the paper's success vs level (Fig. 7)
TRANSFER_DISTANCE = 3.5  # m, the paper's transfer matrix (Fig. 10)
TRANSFER_THRESHOLD = 0.8
PUSH_DURATION = 0.4  # s, the paper's Fig. 6 (forces on all four feet, up to ~100 N each)
PUSH_ONSET = (0.1, 0.5)  # fractions of the episode: the push comes while the robot crosses
WAYPOINT_HEADING_TOLERANCE = 0.5  # rad: a segment ends early once this close to its heading


def load_training(ckpt_dir: str):
    """(training config, trainer, training state) of a run's latest checkpoint; the trainer has
    the networks but no env (it cannot train)."""
    config, trainer, restored, _, _ = load_checkpoint(ckpt_dir)
    return config, trainer, restored["training"]


def load_checkpoint(ckpt_dir: str):
    """(training config, trainer, {"training", "curriculum"}, step, meta) of a run's latest
    checkpoint, everything it saved; the trainer has the networks but no env."""
    step, meta = checkpoint.read_meta(ckpt_dir)
    # The saved values over today's defaults: settings added since the run take their defaults.
    config = common.base_config(meta["config"]["env_name"])
    config.update(meta["config"])
    checkpoint.check_format(meta, ckpt_dir)  # the sizes come from the checkpoint itself

    def unused(*args):
        raise RuntimeError("evaluation builds its own envs")

    # The trainer only needs the sizes to rebuild the networks.
    spec = types.SimpleNamespace(observation_size=meta["observation_size"],
                                 action_size=meta["action_size"], reset=unused, step=unused,
                                 mirror_observation=unused, mirror_action=unused)
    trainer = Trainer(spec, config)
    template = runner.checkpoint_template(trainer.init(jax.random.PRNGKey(0)), meta)
    _, restored, _ = checkpoint.restore(ckpt_dir, template, step)
    return config, trainer, restored, step, meta


def load_policy(ckpt_dir: str, deterministic: bool = True):
    """(training config, policy (obs [..., O], rng=None) -> action [..., A]) of a run's latest
    checkpoint: the Gaussian's mean when `deterministic`, else a sample as in training (needs rng)."""
    config, trainer, training = load_training(ckpt_dir)
    policy = trainer.policy(training, deterministic=deterministic)
    return config, lambda obs, rng=None: policy(obs, rng)


@dataclasses.dataclass(frozen=True)
class Actor:
    """A checkpoint's deterministic policy, split into a function and its parameters:
    `act(params, obs [..., O]) -> action [..., A]`. Checkpoints whose networks have the same sizes
    share one `act`, so an evaluation compiled for one runs the others without compiling again
    (the transfer matrix: 4 compiles, one per terrain, instead of 16)."""
    config: Any  # the training config
    act: Callable
    params: Any  # (observation normalizer, actor params)
    label: str
    step: int  # the checkpoint's training iteration, recorded in every result's settings

    def __call__(self, obs, rng=None):
        return self.act(self.params, obs)


_ACTS: dict[tuple, Callable] = {}  # network sizes -> the first such checkpoint's `Trainer.act`


def load_actor(ckpt_dir: str) -> Actor:
    """The deterministic policy of a run's latest checkpoint, as an `Actor`."""
    config, trainer, restored, step, _ = load_checkpoint(ckpt_dir)
    training = restored["training"]
    p = config.ppo
    sizes = (trainer.env.observation_size, trainer.env.action_size,
             tuple(p.policy_hidden_sizes), tuple(p.value_hidden_sizes), p.activation)
    act = _ACTS.setdefault(sizes, trainer.act)
    label = policy_label(ckpt_dir)
    print(f"{label}: iteration {step} of {ckpt_dir}", flush=True)
    return Actor(config, act, (training.normalizer, training.policy_params), label, step)


def add_readout_arguments(parser: argparse.ArgumentParser, *, robots: int, distance: float,
                          seed: int) -> None:
    """The arguments every read-out of one checkpoint on one level takes (scripts/): --ckpt,
    --terrain (a terrain type or flat ground), --level, --robots, --distance (m), --seed."""
    parser.add_argument("--ckpt", required=True)
    parser.add_argument("--terrain", default="stones_everywhere",
                        choices=tiles.TERRAIN_TYPES + ("flat",))
    parser.add_argument("--level", type=int, default=0)
    parser.add_argument("--robots", type=int, default=robots)
    parser.add_argument("--distance", type=float, default=distance)
    parser.add_argument("--seed", type=int, default=seed)


def eval_env_config(train_config, terrain: str, levels, distance: float, num_terrains: int):
    """The training env config, set up for a fixed-distance test on `levels` of `terrain`."""
    c = config_dict.ConfigDict(train_config.env.to_dict())
    task = c.task
    length = episode_seconds(train_config, distance)
    c.terrain.update(name=terrain, levels=tuple(int(v) for v in levels), num_variants=num_terrains,
                     tile_size=2.0 * math.ceil(distance + 1.0))
    task.update(target_distance=(distance, distance), episode_length=(length, length),
                direction="any" if terrain not in tiles.LINEAR_TERRAINS else "x")
    c.curriculum.mode = "fixed"
    c.randomize.push.enabled = False
    return c


def episode_seconds(train_config, distance: float) -> float:
    """s, a test episode to a target `distance` m away: the longest training episode, longer in
    proportion for targets beyond the farthest trained one."""
    task = train_config.env.task
    return float(task.episode_length[1]) * max(1.0, distance / float(task.target_distance[1]))


_ENVS: dict[str, Any] = {}  # env name and config (JSON) -> the env built from them
_EPISODES: dict[tuple, Callable] = {}  # (env, act) -> the jitted `episodes` of `_first_episodes`
compilations = 0  # how many times `_first_episodes` has traced its episodes (tests read it)


def eval_env(env_name: str, env_config):
    """The env of `env_name` on `env_config`, built once per config: every policy tested on the
    same config then shares its terrain and its compiled episodes."""
    key = env_name + env_config.to_json()
    if key not in _ENVS:
        _ENVS[key] = envs.make(env_name, env_config)
    return _ENVS[key]


def _first_episodes(env, actor: Actor, keys, bands, distance=None, length=None, push=None):
    """[n] success, [n] fall and [n] arrival (within the success radius at some step, alive) of
    each robot's first episode on tile band `bands` [n].

    On an env with targets, `distance` [n] m and `length` [n] s (the env's own by default) move
    each robot's target along the direction the env drew to its own distance and set its
    episode's length (`NavigationEnv.retarget` at the start), so that one env serves a sweep over
    distances. `push` = (start [n] s, end [n] s, force [n, 3] N, world frame), if given, acts on
    each robot's feet from start to end (`NavigationEnv.push_feet`; none by default). The
    compiled episodes are kept per env and `actor.act`: every test on one env, pushed or not, at
    any distances, and the next actor of the same network sizes share one compile."""
    n, task = keys.shape[0], env.config.task
    targets = ()
    if has_targets(env):
        # float32, not weak-typed: the same trace as a sweep's arrays.
        targets = (jnp.full(n, task.target_distance[1], jnp.float32) if distance is None
                   else distance,
                   jnp.full(n, task.episode_length[1], jnp.float32) if length is None else length)
    elif distance is not None or length is not None:
        raise ValueError(f"{type(env).__name__} has no targets to move")
    if push is None:
        push = (jnp.zeros(n), jnp.zeros(n), jnp.zeros((n, 3)))
    if (id(env), actor.act) not in _EPISODES:
        _EPISODES[id(env), actor.act] = _episodes(env, actor.act)
    success, fell, arrived, finished = jax.device_get(
        _EPISODES[id(env), actor.act](actor.params, keys, bands, push, *targets))
    if not finished.all():
        raise RuntimeError("some episodes did not end within the episode length")
    return success, fell, arrived


def has_targets(env) -> bool:
    """Whether `env`'s tasks are targets (a position and heading it observes), which
    `NavigationEnv.retarget` moves; a velocity command's env has none."""
    return any(name == "target_pos" for name, _ in env.layout)


def _episodes(env, act):
    """The jitted (actor params, keys [n], bands [n], push[, distance [n], length [n]]) -> ([n]
    success, [n] fall, [n] arrival, [n] ended), the arguments as in `_first_episodes`."""
    @jax.jit
    def episodes(params, keys, bands, push, *targets):
        global compilations
        compilations += 1
        state = jax.vmap(env.reset_on_band)(keys, bands)
        if targets:
            distance, length = targets
            spawn = state.pipeline_state.qpos[:, :2]
            # A test env at 0 m draws no direction (start distance 0): its targets stay put.
            stretch = distance / jnp.maximum(state.info["start_distance"], 1e-6)
            target = spawn + (state.info["target_pos"] - spawn) * stretch[:, None]
            state = jax.vmap(env.retarget)(state, target, state.info["target_heading"], length)
        push_start, push_end, push_force = push

        def one_step(carry, _):
            state, success, fell, arrived, finished = carry
            now = state.info["step"] * env.dt
            pushed = (now >= push_start) & (now < push_end)
            state = jax.vmap(env.push_feet)(state, jnp.where(pushed[:, None], push_force, 0.0))
            state = jax.vmap(env.step)(state, act(params, state.obs))
            ended = state.done.astype(bool) & ~finished
            success = jnp.where(ended, state.metrics["success"], success)
            fell = jnp.where(ended, state.metrics["fell"], fell)
            arrived = jnp.where(ended, state.metrics["arrived"], arrived)
            return (state, success, fell, arrived, finished | ended), None

        zeros = jnp.zeros(bands.shape[0])
        init = (state, zeros, zeros, zeros, jnp.zeros(bands.shape[0], bool))
        (_, success, fell, arrived, finished), _ = jax.lax.scan(
            one_step, init, None, length=env.max_episode_steps + 1)
        return success, fell, arrived, finished
    return episodes


def success_rates(actor: Actor, train_config, terrain: str, levels, distance: float, trials: int,
                  num_terrains: int, seed: int = 0) -> dict[int, float]:
    """Success rate per level: `trials` robots on each level, one episode each, on the test set
    up from `train_config` (the actor's own, or the terrain's for the transfer matrix)."""
    return level_outcomes(actor, train_config, terrain, levels, distance, trials, num_terrains,
                          seed)["success"]


def level_outcomes(actor: Actor, train_config, terrain: str, levels, distance: float, trials: int,
                   num_terrains: int, seed: int = 0) -> dict[str, dict[int, float]]:
    """{"success": rate per level, "arrived": rate per level} of `success_rates`' test. "arrived"
    counts the robots that came within the success radius at some step, alive, whether or not they
    stayed there to the end: over "success", the share that crossed and walked on or fell after.
    (A velocity policy's env has no target: its robot arrived once it had walked the distance.)"""
    if actor.config.env_name != train_config.env_name:
        raise ValueError(f"{actor.label} was trained on the {actor.config.env_name!r} env; this "
                         f"test runs the {train_config.env_name!r} env")
    env = eval_env(train_config.env_name,
                   eval_env_config(train_config, terrain, levels, distance, num_terrains))
    bands = jnp.repeat(jnp.arange(len(levels), dtype=jnp.int32), trials)
    keys = jax.random.split(jax.random.PRNGKey(seed), bands.shape[0])
    success, _, arrived = _first_episodes(env, actor, keys, bands)
    return {name: {int(level): float(rate) for level, rate in
                   zip(levels, outcome.reshape(len(levels), trials).mean(axis=1))}
            for name, outcome in (("success", success), ("arrived", arrived))}


def success_by_distance(actor: Actor, train_config, terrain: str, level: int, distances,
                        trials: int, num_terrains: int, seed: int = 0) -> dict[float, float]:
    """Success rate per target distance on `level`, the paper's Fig. 8: `trials` robots per
    distance, one episode each. All of them run on one test env, set up for the farthest
    distance (its tile size, the scan's length); each robot's target is moved along its direction
    to its own distance, and its episode lasts `episode_seconds` of that distance. A velocity
    policy's goal is a distance walked, set in its env's config: one env per distance there."""
    distances = [float(d) for d in distances]
    env = eval_env(train_config.env_name,
                   eval_env_config(train_config, terrain, [level], max(distances), num_terrains))
    if not has_targets(env):
        return {d: success_rates(actor, train_config, terrain, [level], d, trials, num_terrains,
                                 seed)[level] for d in distances}
    per_robot = jnp.repeat(jnp.asarray(distances, jnp.float32), trials)
    lengths = jnp.repeat(jnp.asarray([episode_seconds(train_config, d) for d in distances],
                                     jnp.float32), trials)
    # The same spawns, directions and terrains at every distance, as each distance's own test had.
    keys = jnp.tile(jax.random.split(jax.random.PRNGKey(seed), trials), (len(distances), 1))
    success, _, _ = _first_episodes(env, actor, keys, jnp.zeros(per_robot.shape[0], jnp.int32),
                                 per_robot, lengths)
    rates = success.reshape(len(distances), trials).mean(axis=1)
    return {d: float(rate) for d, rate in zip(distances, rates)}


def push_recovery(actor: Actor, train_config, terrain: str, level: int, distance: float, forces,
                  trials: int, num_terrains: int, seed: int = 0,
                  duration: float = PUSH_DURATION) -> dict[str, dict[str, float]]:
    """Success and fall rates per push force, the paper's Fig. 6 as a benchmark.

    Each robot crosses `distance` on `level` as in `success_rates`; once, at a random time in
    the first half of its episode (`PUSH_ONSET`), the same horizontal force of `forces[i]` N in a
    random direction acts on each of its four feet for `duration` s. `trials` robots per force,
    the same terrains, spawns and push directions for every force."""
    env = eval_env(train_config.env_name,
                   eval_env_config(train_config, terrain, [level], distance, num_terrains))
    forces = jnp.asarray(forces, jnp.float32)
    key = jax.random.PRNGKey(seed)
    episode_keys, angle_key, onset_key = jax.random.split(key, 3)
    keys = jnp.tile(jax.random.split(episode_keys, trials), (forces.shape[0], 1))
    angle = jnp.tile(jax.random.uniform(angle_key, (trials,), maxval=2 * jnp.pi), forces.shape[0])
    length = float(env.config.task.episode_length[1])
    onset = jnp.tile(jax.random.uniform(onset_key, (trials,), minval=PUSH_ONSET[0] * length,
                                        maxval=PUSH_ONSET[1] * length), forces.shape[0])
    direction = jnp.stack([jnp.cos(angle), jnp.sin(angle), jnp.zeros_like(angle)], axis=-1)
    push = (onset, onset + duration, jnp.repeat(forces, trials)[:, None] * direction)
    success, fell, _ = _first_episodes(env, actor, keys, jnp.zeros(keys.shape[0], jnp.int32),
                                    push=push)
    success = success.reshape(-1, trials).mean(axis=1)
    fell = fell.reshape(-1, trials).mean(axis=1)
    return {"success_by_force": {f"{f:g}": float(v) for f, v in zip(forces.tolist(), success)},
            "fell_by_force": {f"{f:g}": float(v) for f, v in zip(forces.tolist(), fell)}}


def waypoint_courses(rng, spawn, count: int, radius: float):
    """[n, count, 2] waypoints and [n, count] headings: a closed polygon of `count` corners on a
    circle of `radius` m around each spawn point [n, 2], walked from a random corner, with a
    random target heading at each corner (so segments go forwards, sideways and backwards)."""
    start_key, heading_key = jax.random.split(rng)
    n = spawn.shape[0]
    corner = (jax.random.uniform(start_key, (n, 1), maxval=2 * jnp.pi)
              + 2 * jnp.pi * jnp.arange(count) / count)
    points = spawn[:, None, :] + radius * jnp.stack([jnp.cos(corner), jnp.sin(corner)], axis=-1)
    headings = jax.random.uniform(heading_key, (n, count), minval=-jnp.pi, maxval=jnp.pi)
    return points, headings


def follow_waypoints(policy, train_config, terrain: str, level: int, count: int, radius: float,
                     segment_time: float, trials: int, num_terrains: int, seed: int = 0,
                     heading_tolerance: float = WAYPOINT_HEADING_TOLERANCE, traced: int = 4):
    """The paper's Fig. 5 as a benchmark: each robot walks a course of `count` waypoints
    (`waypoint_courses`), each a target position and heading given through
    `NavigationEnv.retarget` with `segment_time` s to reach it. A segment ends when the robot is
    within `success_radius` and `heading_tolerance` rad of its waypoint, or when its time is up
    (one control step early, so that the env does not time the episode out); the waypoint counts
    as reached if the robot is then within `success_radius`. A fall ends the course.

    Returns (summary dict, the env, the first `traced` robots' trace: "qpos" [steps, traced, nq],
    "waypoint" [steps, traced] (the index of the one they walk to, `count` when done) and "alive"
    [steps, traced] (false from a fall on), their [traced, count, 2] waypoints and [traced, count]
    headings)."""
    if train_config.env_name != "navigation":
        raise ValueError(f"waypoint following gives target positions and headings: it needs a "
                         f"navigation policy, not {train_config.env_name!r}")
    env = envs.make(train_config.env_name,
                    eval_env_config(train_config, terrain, [level], radius, num_terrains))
    radius_ok = float(env.config.task.success_radius)
    n = trials
    reset_key, course_key = jax.random.split(jax.random.PRNGKey(seed))
    steps = count * int(math.ceil(segment_time / env.dt))

    @jax.jit
    def courses(keys):
        state = jax.vmap(env.reset_on_band, in_axes=(0, None))(keys, jnp.int32(0))
        points, headings = waypoint_courses(course_key, state.pipeline_state.qpos[:, :2], count,
                                            radius)
        retarget = jax.vmap(env.retarget, in_axes=(0, 0, 0, None))
        rows = jnp.arange(n)
        state = retarget(state, points[:, 0], headings[:, 0], segment_time)

        def one_step(carry, _):
            state, index, alive, reached, taken, started, fell = carry
            state = jax.vmap(env.step)(state, policy(state.obs))
            active = alive & (index < count)
            fell = fell | (active & (state.metrics["fell"] > 0) & (state.done > 0))
            alive = alive & (state.done == 0)
            qpos = state.pipeline_state.qpos
            current = jnp.minimum(index, count - 1)
            distance = jnp.linalg.norm(points[rows, current] - qpos[:, :2], axis=-1)
            yaw = jax.vmap(navigation.yaw_of)(qpos[:, 3:7])
            heading_error = jnp.abs(navigation.wrap_angle(headings[rows, current] - yaw))
            now = state.info["step"] * env.dt
            time_left = state.info["episode_length"] - now
            arrived = (distance < radius_ok) & (heading_error < heading_tolerance)
            over = active & alive & (arrived | (time_left <= env.dt + 1e-6))
            hit = over & (distance < radius_ok)
            reached = reached.at[rows, current].set(reached[rows, current] | hit)
            taken = taken.at[rows, current].set(jnp.where(hit, now - started, taken[rows, current]))
            started = jnp.where(over, now, started)
            index = index + over
            nxt = jnp.minimum(index, count - 1)
            moved = retarget(state, points[rows, nxt], headings[rows, nxt], segment_time)
            state = jax.vmap(navigation.select)(over & (index < count), moved, state)
            trace = {"qpos": qpos[:traced], "waypoint": index[:traced], "alive": alive[:traced]}
            return (state, index, alive, reached, taken, started, fell), trace

        init = (state, jnp.zeros(n, jnp.int32), jnp.ones(n, bool), jnp.zeros((n, count), bool),
                jnp.full((n, count), jnp.nan), jnp.zeros(n), jnp.zeros(n, bool))
        (_, _, _, reached, taken, _, fell), trace = jax.lax.scan(one_step, init, None,
                                                                 length=steps)
        return reached, taken, fell, trace, points[:traced], headings[:traced]

    reached, taken, fell, trace, points, headings = jax.device_get(
        courses(jax.random.split(reset_key, n)))
    summary = {"waypoints_reached": float(reached.mean()),
               "courses_completed": float((reached.all(axis=1) & ~fell).mean()),
               "fell": float(fell.mean()),
               # s from a waypoint's command to the end of its segment, over the reached ones
               "mean_segment_time_s": float(np.nanmean(taken)) if reached.any() else None}
    return summary, env, trace, np.asarray(points), np.asarray(headings)


def _plot_courses(trace, points, headings, radius: float, title: str, out: pathlib.Path):
    """Top view of the traced robots' paths (relative to their spawn, up to a fall: the fall's own
    step holds the auto-reset's new episode) and their waypoints."""
    fig, ax = plt.subplots(figsize=(4.6, 4.6), layout="constrained")
    xy, alive = trace["qpos"][..., :2], trace["alive"]
    for i in range(xy.shape[1]):
        origin = xy[0, i]
        path = xy[:int(alive[:, i].sum()), i] - origin
        line, = ax.plot(path[:, 0], path[:, 1], lw=1.2)
        corners = points[i] - origin
        ax.quiver(corners[:, 0], corners[:, 1], np.cos(headings[i]), np.sin(headings[i]),
                  color=line.get_color(), angles="xy", scale=8, width=0.006)
    ax.add_patch(plt.Circle((0, 0), radius, fill=False, ls=":", color="grey"))
    ax.set_aspect("equal")
    ax.set_xlabel("x from spawn (m)")
    ax.set_ylabel("y from spawn (m)")
    ax.set_title(title, fontsize=9)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _parse_levels(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(v) for v in text.split(",")]


def transfer_value(rates: dict[int, float]) -> int:
    """Highest level with success >= 80 % among consecutive levels from 0; -1 if level 0 fails."""
    best = -1
    for level in sorted(rates):
        if rates[level] < TRANSFER_THRESHOLD:
            break
        best = level
    return best


def _distinct_labels(actors: list[Actor]) -> list[Actor]:
    """The actors with labels no two share, so that no curve or JSON entry hides another: a label
    that several take (two runs' folders of one name, or a run's and its shipped copy) gets each
    one's iteration after it ("s2@1346", "s2@1539"), then a "-2", "-3" ... if that is taken too."""
    names = collections.Counter(actor.label for actor in actors)
    seen = collections.Counter()
    out = []
    for actor in actors:
        label = actor.label if names[actor.label] == 1 else f"{actor.label}@{actor.step}"
        seen[label] += 1
        if seen[label] > 1:
            label = f"{label}-{seen[label]}"
        out.append(dataclasses.replace(actor, label=label))
    return out


def policy_label(ckpt: str) -> str:
    """A checkpoint folder's name in a plot's legend: its own, or its run's for a workdir's
    `checkpoints` folder (every training run's), which would otherwise all read "checkpoints"."""
    path = pathlib.Path(ckpt).resolve()
    return path.parent.name if path.name == "checkpoints" else path.name


def _plot(x, series: dict, xlabel: str, title: str, out: pathlib.Path):
    fig, ax = plt.subplots(figsize=(5.5, 3.6), layout="constrained")
    for label, y in series.items():
        ax.plot(x, y, marker="o", label=label)
    if all(float(v).is_integer() for v in x):  # levels, forces, whole metres: no ticks between
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.legend()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def transfer_cell(value: int, rates: dict[int, float]) -> str:
    """A transfer-matrix cell's text from its value and success rate per level: "L/9", or "<0"
    with the level crossed most often and that rate (the lower level on a tie), so that a matrix
    of policies short of 80 % still shows where each comes closest."""
    if value >= 0:
        return f"{value}/9"
    level = max(sorted(rates), key=lambda k: rates[k])
    return f"<0\nbest L{level}: {rates[level]:.2f}"


def _plot_matrix(matrix: dict, rates: dict, policies, terrain_names, distance: float,
                 out: pathlib.Path):
    values = np.array([[matrix[p][t] for t in terrain_names] for p in policies], float)
    # Cells wide enough for a "<0" cell's two lines of text, however many terrains and policies.
    fig, ax = plt.subplots(figsize=(2.0 + 1.5 * len(terrain_names), 1.8 + 0.8 * len(policies)),
                           layout="constrained")
    ax.imshow(values, cmap="viridis", vmin=-1, vmax=9, aspect="auto")
    ax.set_xticks(range(len(terrain_names)), terrain_names, rotation=30, ha="right")
    ax.set_yticks(range(len(policies)), policies)
    ax.set_xlabel("test terrain")
    ax.set_ylabel("policy")
    for i in range(len(policies)):
        for j in range(len(terrain_names)):
            v = int(values[i, j])
            ax.text(j, i, transfer_cell(v, rates[policies[i]][terrain_names[j]]), ha="center",
                    va="center", color="white" if v < 5 else "black", fontsize=8)
    ax.set_title(f"max level crossed for {distance:g} m with >= 80 % success\n"
                 "(<0: the level crossed most often, and how often)", fontsize=9)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--ckpt", nargs="+", default=[],
                        help="a run's checkpoint directory; several for success vs level or "
                             "distance, one line each (each tested as its own run trained it)")
    parser.add_argument("--terrain", default="stones_everywhere", choices=tiles.TERRAIN_TYPES)
    parser.add_argument("--levels", default="0-9", help="e.g. 0-9 or 0,5,9")
    parser.add_argument("--distance", type=float, default=None,
                        help=f"m, {DISTANCE} by default ({TRANSFER_DISTANCE} for --transfer)")
    parser.add_argument("--level", type=int, default=9, help="the level for --distances")
    parser.add_argument("--distances", help="comma-separated distances: success vs distance")
    parser.add_argument("--transfer", action="store_true", help="the transferability matrix")
    parser.add_argument("--ckpts", nargs="+", default=[], help="NAME=DIR pairs for --transfer")
    parser.add_argument("--variants", default="proposed",
                        help="--transfer: config variants each terrain's test is set up from "
                             "(e.g. tiny, for a quick matrix on a CPU)")
    parser.add_argument("--waypoints", action="store_true",
                        help="waypoint following on --level (the paper's Fig. 5)")
    parser.add_argument("--count", type=int, default=6, help="waypoints per course")
    parser.add_argument("--radius", type=float, default=2.0,
                        help="m, the course's circle around the spawn point")
    parser.add_argument("--segment-time", type=float, default=4.0, help="s per waypoint")
    parser.add_argument("--push", action="store_true",
                        help="push recovery on --level over --distance (the paper's Fig. 6)")
    parser.add_argument("--forces", default="0,25,50,75,100,150",
                        help=f"N on each foot for {PUSH_DURATION} s, comma-separated")
    parser.add_argument("--trials", type=int, default=1000,
                        help="robots per level (distance, force; courses for --waypoints)")
    parser.add_argument("--terrains", type=int, default=10, help="randomized tiles per level")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results"))
    parser.add_argument("--name", default=None, help="file name stem of the outputs")
    args = parser.parse_args(argv)
    if args.trials < 1 or args.terrains < 1:
        parser.error("--trials and --terrains must be at least 1")
    if args.waypoints and (args.count < 1 or args.radius <= 0 or args.segment_time <= 0):
        parser.error("--waypoints needs --count >= 1, --radius > 0 and --segment-time > 0")
    if args.waypoints and args.push:
        parser.error("--waypoints and --push are separate evaluations: give one")
    try:
        forces = [float(f) for f in args.forces.split(",")]
    except ValueError:
        parser.error(f"--forces must be comma-separated numbers (N), got {args.forces!r}")
    if len(args.ckpt) > 1 and (args.waypoints or args.push):
        parser.error("--waypoints and --push take one --ckpt")
    if args.variants != "proposed" and not args.transfer:
        parser.error("--variants sets up the --transfer tests; the other tests use each "
                     "checkpoint's own config")
    distances = []
    if args.distances:
        try:
            distances = [float(d) for d in args.distances.split(",")]
        except ValueError:
            pass
        if not distances or min(distances) < 0:
            parser.error("--distances must be comma-separated distances of 0 m or more, "
                         f"got {args.distances!r}")
    if args.distance is None:
        args.distance = TRANSFER_DISTANCE if args.transfer else DISTANCE
    args.out.mkdir(parents=True, exist_ok=True)
    settings = {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(args).items()}
    settings.update(date=datetime.date.today().isoformat(), device=jax.devices()[0].device_kind)
    start = time.time()

    if args.transfer:
        pairs = [p.split("=", 1) for p in args.ckpts]
        if not pairs or any(len(p) != 2 for p in pairs):
            parser.error("--transfer needs --ckpts NAME=DIR [NAME=DIR ...]")
        if len({name for name, _ in pairs}) < len(pairs):
            parser.error(f"--ckpts names must differ, got {[name for name, _ in pairs]}")
        try:  # a mistyped variant stops here, before any checkpoint is loaded
            test_configs = {t: configs.for_terrain(t, args.variants) for t in tiles.TERRAIN_TYPES}
        except ValueError as error:
            parser.error(str(error))
        actors = {name: load_actor(directory) for name, directory in pairs}
        settings["checkpoint_steps"] = {name: actor.step for name, actor in actors.items()}
        matrix, rates, arrivals = ({name: {} for name in actors} for _ in range(3))
        stem = args.name or "transfer"
        result = {"transfer_matrix": matrix, "success_by_level": rates,
                  "arrived_by_level": arrivals, "settings": settings}
        # Every policy meets the same test on a terrain, set up from the config trained on it
        # (its episode length, spawn yaw, randomization), and shares one compile there.
        for terrain, test_config in test_configs.items():
            for name, actor in actors.items():
                outcomes = level_outcomes(actor, test_config, terrain,
                                          list(range(tiles.NUM_LEVELS)), args.distance,
                                          args.trials, args.terrains, args.seed)
                r = rates[name][terrain] = outcomes["success"]
                arrivals[name][terrain] = outcomes["arrived"]
                matrix[name][terrain] = transfer_value(r)
                print(f"{name} on {terrain}: {matrix[name][terrain]} (success {r}; arrived "
                      f"{ {k: round(v, 3) for k, v in outcomes['arrived'].items()} })", flush=True)
                # Written after every cell, so a run stopped by a time limit keeps what it did.
                _write_result(args.out / f"{stem}.json", result, start, complete=False)
        _plot_matrix(matrix, rates, [p[0] for p in pairs], list(tiles.TERRAIN_TYPES),
                     args.distance, args.out / f"{stem}.png")
    elif args.waypoints or args.push:
        if not args.ckpt:
            parser.error("--waypoints and --push need --ckpt")
        actor = load_actor(args.ckpt[0])
        settings["checkpoint_steps"] = {actor.label: actor.step}
        config = actor.config
        if args.waypoints:
            summary, _, trace, points, headings = follow_waypoints(
                actor, config, args.terrain, args.level, args.count, args.radius,
                args.segment_time, args.trials, args.terrains, args.seed)
            print(" | ".join(f"{k} {v}" for k, v in summary.items()), flush=True)
            stem = args.name or f"waypoints_{args.terrain}_level{args.level}"
            result = {"waypoints": summary, "settings": settings}
            _plot_courses(trace, points, headings, args.radius,
                          f"{args.terrain}, level {args.level}: {summary['waypoints_reached']:.0%}"
                          " of waypoints reached", args.out / f"{stem}.png")
        else:
            result = push_recovery(actor, config, args.terrain, args.level, args.distance,
                                   forces, args.trials, args.terrains, args.seed)
            for f in result["success_by_force"]:
                print(f"{f} N per foot: success {result['success_by_force'][f]:.3f}, "
                      f"fell {result['fell_by_force'][f]:.3f}", flush=True)
            stem = args.name or f"push_recovery_{args.terrain}_level{args.level}"
            result["settings"] = dict(settings, duration=PUSH_DURATION, onset=PUSH_ONSET)
            _plot(forces, {"success": list(result["success_by_force"].values()),
                           "fell": list(result["fell_by_force"].values())},
                  f"force on each foot for {PUSH_DURATION} s (N)",
                  f"{args.terrain}, level {args.level}, {args.distance:g} m", args.out / f"{stem}.png")
    else:
        if not args.ckpt:
            parser.error("--ckpt is required")
        actors = _distinct_labels([load_actor(d) for d in args.ckpt])
        settings["checkpoint_steps"] = {actor.label: actor.step for actor in actors}
        if args.distances:
            xs = distances
            axis, xlabel = "distance", "distance (m)"
            title = f"{args.terrain}, level {args.level}"
            stem = args.name or f"success_vs_distance_{args.terrain}_level{args.level}"

            def curve_of(actor):
                return {str(d): v for d, v in success_by_distance(
                    actor, actor.config, args.terrain, args.level, xs, args.trials,
                    args.terrains, args.seed).items()}, None
        else:
            xs, axis, xlabel = _parse_levels(args.levels), "level", "level"
            title = f"{args.terrain}, {args.distance:g} m"
            stem = args.name or f"success_vs_level_{args.terrain}_{args.distance:g}m"

            def curve_of(actor):
                outcomes = level_outcomes(actor, actor.config, args.terrain, xs, args.distance,
                                          args.trials, args.terrains, args.seed)
                return tuple({str(k): v for k, v in outcomes[name].items()}
                             for name in ("success", "arrived"))
        key = f"success_by_{axis}"
        curves, arrivals = {}, {}
        for actor in actors:
            curves[actor.label], arrived = curve_of(actor)
            line = ", ".join(f"{axis} {x} {v:.3f}" for x, v in curves[actor.label].items())
            if arrived is not None:
                arrivals[actor.label] = arrived
                line += " | arrived: " + ", ".join(f"{v:.3f}" for v in arrived.values())
            print(f"{actor.label}: {line}", flush=True)

        def one_or_all(per_label):  # one checkpoint: {x: rate}; several: {label: {x: rate}}
            return per_label[actors[0].label] if len(actors) == 1 else per_label
        result = {key: one_or_all(curves), "settings": settings}
        if arrivals:
            result["arrived_by_level"] = one_or_all(arrivals)
        _plot(xs, {label: list(c.values()) for label, c in curves.items()}, xlabel, title,
              args.out / f"{stem}.png")
    _write_result(args.out / f"{stem}.json", result, start, complete=True)
    print(args.out / f"{stem}.json")
    return result


def _write_result(path: pathlib.Path, result: dict, start: float, *, complete: bool) -> None:
    """Writes `result` as JSON, its settings stamped with the seconds since `start` and whether
    every test it set out to run is in it; through a temporary file, so a stop mid-write never
    leaves a truncated file in place of the last complete one."""
    result["settings"].update(seconds=time.time() - start, complete=complete)
    partial = path.with_suffix(".json.tmp")
    partial.write_text(json.dumps(result, indent=2))
    partial.replace(path)


if __name__ == "__main__":
    main()
