"""Render a policy's episode to a GIF with MuJoCo's offscreen renderer.

    python render.py --ckpt DIR --terrain stones_everywhere --level 5 [--distance 4] [--out FILE]
    python render.py --ckpt DIR --level 9 --waypoints [--count 6 --radius 2 --segment-time 4]

The episode runs in MJX (CPU or GPU) on one tile of the chosen terrain and level, with a target
`--distance` metres away (drawn as a green marker with its heading), or, with `--waypoints`, along a
course of waypoints as `evaluate.py --waypoints` walks them (the current one green, the others
grey; the paper's Fig. 5); frames are rendered on the CPU
from the recorded states, following the robot with the model's `track` camera. Rendering needs an
OpenGL backend: `MUJOCO_GL=egl` on a GPU machine, `MUJOCO_GL=osmesa` on a CPU (Debian/Ubuntu:
`apt-get install libosmesa6`); osmesa is the default when MUJOCO_GL is unset.
"""

from __future__ import annotations

import argparse
import os
import pathlib

os.environ.setdefault("MUJOCO_GL", "osmesa")

import imageio.v2 as imageio  # noqa: E402
import jax  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import envs  # noqa: E402
import evaluate  # noqa: E402
from terrains import tiles  # noqa: E402


def record_episode(policy, train_config, terrain: str, level: int, distance: float, seed: int):
    """(env, [steps, nq] qpos per control step, target xy, target heading) of one episode."""
    config = evaluate.eval_env_config(train_config, terrain, [level], distance, num_terrains=1)
    env = envs.make(train_config.env_name, config)
    step = jax.jit(env.step)
    # Committed to the device that the policy's actions come from: jit compiles the step anew
    # for each mix of committed and uncommitted arguments, and the reset's output is uncommitted
    # (a second compile of the step, 28 s of a 128 s render on 2 CPU cores).
    state = jax.device_put(jax.jit(env.reset_on_band)(jax.random.PRNGKey(seed), 0),
                           jax.devices()[0])
    target = np.asarray(state.info["target_pos"])
    heading = float(state.info["target_heading"])
    frames = [np.asarray(state.pipeline_state.qpos)]
    for _ in range(env.max_episode_steps):
        state = step(state, policy(state.obs))
        if bool(state.done):
            break
        frames.append(np.asarray(state.pipeline_state.qpos))
    return env, np.stack(frames), target, heading


def record_course(policy, train_config, terrain: str, level: int, count: int, radius: float,
                  segment_time: float, seed: int):
    """(env, [steps, nq] qpos, [count, 2] waypoints, [count] headings, [steps] index of the
    waypoint walked to) of one robot's course, up to its fall or its last waypoint."""
    _, env, trace, points, headings = evaluate.follow_waypoints(
        policy, train_config, terrain, level, count, radius, segment_time, trials=1,
        num_terrains=1, seed=seed, traced=1)
    qpos, current = course_frames(trace, count)
    return env, qpos, points[0], headings[0], current


def course_frames(trace: dict, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The first traced robot's [frames, nq] qpos and [frames] waypoint index (of `count`) from a
    `follow_waypoints` trace, up to the step that reaches its last waypoint, or up to its fall
    (the fall's own step holds the auto-reset's new episode, so it is left out)."""
    qpos, current, alive = trace["qpos"][:, 0], trace["waypoint"][:, 0], trace["alive"][:, 0]
    walking = alive & (current < count)
    if walking.all():
        return qpos, np.minimum(current, count - 1)
    stop = int(np.argmin(walking))  # the first step past the course: its last waypoint, or a fall
    end = stop + int(alive[stop])
    return qpos[:end], np.minimum(current[:end], count - 1)


def render_frames(model: mujoco.MjModel, qpos: np.ndarray, targets: np.ndarray,
                  headings: np.ndarray, current: np.ndarray, width: int,
                  height: int) -> list[np.ndarray]:
    """Frames of `qpos` [frames, nq] with the targets [k, 2] and headings [k] drawn, the one
    `current` [frames] names green and the others grey."""
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    images = []
    for q, now in zip(qpos, current):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="track")
        for i, (target, heading) in enumerate(zip(targets, headings)):
            _add_target(renderer.scene, target, heading,
                        (0.1, 0.9, 0.2, 0.8) if i == now else (0.6, 0.6, 0.6, 0.6))
        images.append(renderer.render().copy())
    renderer.close()
    return images


def _add_target(scene, target, heading, rgba):
    """A sphere at `target` [2] and an arrow along `heading` (rad) after the scene's geoms."""
    if scene.ngeom + 2 > scene.maxgeom:
        return
    marker = np.array([target[0], target[1], 0.05])
    _next_decor_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.08, 0.0, 0.0]), marker, rgba)
    tip = marker + 0.5 * np.array([np.cos(heading), np.sin(heading), 0.0])
    arrow = _next_decor_geom(scene, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), marker, rgba)
    mujoco.mjv_connector(arrow, mujoco.mjtGeom.mjGEOM_ARROW, 0.03, marker, tip)


def _next_decor_geom(scene, geom_type, size, pos, rgba):
    """The scene's next geom slot, every field set: a fresh scene's slots hold uninitialised
    memory (a stray material id there made `mjr_render` crash in `settexture`), and
    `mjv_connector` sets only type, size, pos and mat."""
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, geom_type, size, pos, np.eye(3).ravel(), np.asarray(rgba, np.float32))
    geom.objtype, geom.objid = mujoco.mjtObj.mjOBJ_UNKNOWN, -1
    geom.category, geom.segid = mujoco.mjtCatBit.mjCAT_DECOR, -1
    scene.ngeom += 1
    return geom


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--ckpt", required=True, help="a run's checkpoint directory")
    parser.add_argument("--terrain", default="stones_everywhere", choices=tiles.TERRAIN_TYPES)
    parser.add_argument("--level", type=int, default=5)
    parser.add_argument("--distance", type=float, default=4.0)
    parser.add_argument("--waypoints", action="store_true", help="walk a course of waypoints")
    parser.add_argument("--count", type=int, default=6, help="waypoints per course")
    parser.add_argument("--radius", type=float, default=2.0, help="m, the course's circle")
    parser.add_argument("--segment-time", type=float, default=4.0, help="s per waypoint")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=320)
    parser.add_argument("--every", type=int, default=2, help="render every n-th control step")
    parser.add_argument("--out", type=pathlib.Path, default=None)
    args = parser.parse_args(argv)
    train_config, policy = evaluate.load_policy(args.ckpt)
    if args.waypoints:
        env, qpos, targets, headings, current = record_course(
            policy, train_config, args.terrain, args.level, args.count, args.radius,
            args.segment_time, args.seed)
        name = f"{args.terrain}_level{args.level}_waypoints.gif"
    else:
        env, qpos, target, heading = record_episode(policy, train_config, args.terrain,
                                                    args.level, args.distance, args.seed)
        targets, headings, current = target[None], np.array([heading]), np.zeros(len(qpos), int)
        name = f"{args.terrain}_level{args.level}.gif"
    images = render_frames(env.mj_model, qpos[::args.every], targets, headings,
                           current[::args.every], args.width, args.height)
    out = args.out or pathlib.Path("results/clips") / name
    out.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(out, images, duration=env.dt * args.every, loop=0)
    print(f"{out}: {len(images)} frames, {len(qpos) * env.dt:.2f} s of episode, final distance "
          f"{np.linalg.norm(qpos[-1, :2] - targets[current[-1]]):.2f} m")
    return out


if __name__ == "__main__":
    main()
