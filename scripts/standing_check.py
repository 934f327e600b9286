"""Standing still under PD (zero actions) on the Stones-Everywhere spawn platform, per friction cone
and friction: what the contact solver reports and whether the robot holds its stance.

    python scripts/standing_check.py --cones pyramidal elliptic --frictions 0.4 0.5 0.6 0.8 1.0
    python scripts/standing_check.py --cones elliptic --set sim.iterations=2   # a solver variant

For each (cone, friction), `--robots` robots (random spawn yaw, jitter and joint offsets, the env's
reset; no other randomization, no pushes) stand for `--seconds` through `NavigationEnv.step`; over
all but the first 0.5 s (the landing) it prints the largest single-foot contact force, the mean sum
of the four feet's force magnitudes over the robot's weight (1.12 for a converged solver on a robot
at rest: the magnitudes include the stance's friction forces), the share of control steps with a
foot over the contact-force penalty's threshold, the base height at the end and how far the base
slid. The force is read at each control step's last physics step, as the reward reads it.
"""

from __future__ import annotations

import argparse
import sys
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import bench  # noqa: E402
import envs  # noqa: E402
from envs import randomize  # noqa: E402


def standing(cone: str, frictions, robots: int, seconds: float, seed: int = 0,
             overrides=()) -> list[dict]:
    if any(pair.partition("=")[0] == "sim.cone" for pair in overrides):
        raise ValueError("the cone is chosen with --cones (each cone gets its own rows), "
                         "not --set sim.cone")
    config = bench.apply_overrides(envs.default_config("navigation"), overrides)
    config.terrain.update(levels=(0,), num_variants=1, tile_size=4.0)
    config.task.episode_length = (seconds + 1.0, seconds + 1.0)
    config.sim.cone = cone
    for name in config.randomize:  # neutral physics and no pushes; the friction is set per robot
        config.randomize[name].enabled = False
    env = envs.make("navigation", config)
    weight = float(np.sum(env.mj_model.body_mass)) * 9.81
    threshold = config.rewards.contact_force.threshold
    steps = int(round(seconds / env.dt))
    settle = int(round(0.5 / env.dt))
    friction = jnp.repeat(jnp.asarray(frictions, jnp.float32), robots)
    keys = jax.random.split(jax.random.PRNGKey(seed), friction.shape[0])

    def run(key, mu):
        state = env.reset_on_band(key, jnp.int32(0))
        physics = state.info["physics"]._replace(friction=mu)
        state = state.replace(info={**state.info, "physics": physics})
        model = randomize.apply(env.mjx_model, physics, env._base_body, env._friction_geoms)
        start = state.pipeline_state.qpos[:2]

        def one(state, _):
            state = env.step(state, jnp.zeros(env.action_size))
            return state, (env._feet_force(model, state.pipeline_state), state.done)

        state, (force, done) = jax.lax.scan(one, state, None, length=steps)
        slide = jnp.linalg.norm(state.pipeline_state.qpos[:2] - start)
        return force, done, state.pipeline_state.qpos[2], slide

    force, done, height, slide = jax.device_get(jax.jit(jax.vmap(run))(keys, friction))
    rows = []
    for i, mu in enumerate(frictions):
        part = slice(i * robots, (i + 1) * robots)
        f = force[part, settle:]  # [robots, steps, 4]
        rows.append(dict(cone=cone, friction=float(mu), max_foot_force=float(f.max()),
                         force_sum_over_weight=float(f.sum(-1).mean() / weight),
                         steps_over_threshold=float((f.max(-1) > threshold).mean()),
                         base_height=float(height[part].mean()), slide=float(slide[part].mean()),
                         fell=float(done[part].any(axis=1).mean())))
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cones", nargs="+", default=["pyramidal", "elliptic"])
    parser.add_argument("--frictions", type=float, nargs="+", default=[0.4, 0.5, 0.6, 0.8, 1.0])
    parser.add_argument("--robots", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override an env config value, e.g. sim.iterations=2")
    args = parser.parse_args(argv)
    print("cone       friction  max foot [N]  sum/weight  steps>700N  base z [m]  slide [m]  fell")
    for cone in args.cones:
        try:
            rows = standing(cone, args.frictions, args.robots, args.seconds, overrides=args.set)
        except ValueError as error:
            parser.error(str(error))
        for r in rows:
            print(f"{r['cone']:<10} {r['friction']:8.2f} {r['max_foot_force']:13.0f} "
                  f"{r['force_sum_over_weight']:11.2f} {r['steps_over_threshold']:11.3f} "
                  f"{r['base_height']:11.3f} {r['slide']:10.3f} {r['fell']:5.2f}")


if __name__ == "__main__":
    main()
