"""Counts simulation blow-ups under random actions on Stones-Everywhere (the blow-up guard's trigger).

    python scripts/count_blowups.py [--levels 0 1] [--envs 256] [--steps 300] [--[no-]knee-collision]
                                    [--terms] [--set sim.sphere_heightfield=mjx ...]

Each step draws actions from N(0, 1) (the initial policy's spread), steps every env and counts the
env-steps whose state blew up (non-finite, or faster than `termination.blowup_speed`).
`--set sim.sphere_heightfield=mjx` uses MJX's own sphere-heightfield collider instead of
`envs/hfield_contacts.py`'s, to show what ours changes. `--terms` also prints what each reward
term costs per second of the episodes that ended (what the initial policy's noise is charged).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import jax  # noqa: E402
import numpy as np  # noqa: E402

import bench  # noqa: E402
import envs  # noqa: E402
from configs import se  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--levels", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--variants", type=int, default=2)
    parser.add_argument("--envs", type=int, default=256)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--knee-collision", action=argparse.BooleanOptionalAction, default=None,
                        help="knee spheres collide with the terrain too, or not "
                             "(env.sim.knee_collision; the config's default when not given)")
    parser.add_argument("--terms", action="store_true",
                        help="each reward term's sum per second over the episodes that ended")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override an env config value, e.g. sim.timestep=0.01")
    args = parser.parse_args(argv)

    try:
        config = bench.apply_overrides(se.get_config().env, args.set)
    except ValueError as error:
        parser.error(str(error))
    config.terrain.update(levels=tuple(args.levels), num_variants=args.variants)
    if args.knee_collision is not None:
        config.sim.knee_collision = args.knee_collision
    env = envs.make("navigation", config)  # installs its sphere-heightfield collider
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(args.seed), args.envs))
    step = jax.jit(jax.vmap(env.step))
    rng = np.random.default_rng(args.seed)
    blowups = ends = 0
    ended_time, term_sums = 0.0, {}
    for _ in range(args.steps):
        state = step(state, rng.normal(size=(args.envs, env.action_size)).astype(np.float32))
        blowups += int(np.sum(np.asarray(state.metrics["blowup"]) > 0))
        done = np.asarray(state.done) > 0
        ends += int(np.sum(done))
        ended_time += float(np.sum(np.asarray(state.metrics["episode_time"])[done]))
        for key, value in state.metrics.items():
            if key.startswith("sum/"):
                term_sums[key[4:]] = term_sums.get(key[4:], 0.0) + float(np.sum(np.asarray(value)[done]))
    print(f"{config.sim.sphere_heightfield} collider: {blowups} blow-ups in "
          f"{args.envs * args.steps} env-steps ({ends} episodes ended), levels {args.levels}"
          f"{', knees collide' if config.sim.knee_collision else ', feet only'}"
          f"{', ' + ' '.join(args.set) if args.set else ''}")
    if args.terms:
        print(f"reward per second over {ends} ended episodes ({ended_time:.1f} s):")
        for name, total in sorted(term_sums.items(), key=lambda kv: kv[1]):
            print(f"  {name:22s} {total / max(ended_time, 1e-9):+9.3f}")


if __name__ == "__main__":
    main()
