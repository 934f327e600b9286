"""How much memory a training iteration and an evaluation need, from their compiled programs.

    JAX_PLATFORMS=cpu python scripts/memory_check.py [--terrain stones_everywhere] [--envs 4096]
                                [--eval-robots 2000] [--variants tiny] [--out FILE.json]

Compiles, without running, the jitted training iteration of the config trained on `--terrain`
(`configs.for_terrain`: the generalist's on Stones-Everywhere) at `--envs` robots, and
`evaluate.py`'s episodes on that terrain at `--eval-robots` robots (10 levels, 3.5 m), on abstract
inputs, and prints XLA's `memory_analysis()` of each: temporaries, arguments and outputs in GB.
It sizes the memory shares of runs side by side on one GPU (`ARM_MEM_FRACTION`,
`XLA_PYTHON_CLIENT_MEM_FRACTION`) before device time is spent. The figures are the backend's that
compiles them (the CPU's here); a GPU's differ, though not by orders of magnitude.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp

import configs
import envs
import evaluate
from agents.ppo import Trainer
from terrains import tiles


def _report(compiled, seconds: float) -> dict:
    m = compiled.memory_analysis()
    return dict(temp_gb=m.temp_size_in_bytes / 1e9, argument_gb=m.argument_size_in_bytes / 1e9,
                output_gb=m.output_size_in_bytes / 1e9, compile_s=seconds)


def iteration_memory(config) -> dict:
    env = envs.make(config.env_name, config.env)
    trainer = Trainer(env, config)
    key = jax.random.PRNGKey(0)
    state = jax.eval_shape(trainer.init, key)
    n = config.ppo.num_envs
    env_state = jax.eval_shape(lambda k: jax.vmap(env.reset)(jax.random.split(k, n)), key)
    start = time.time()
    compiled = trainer.iteration.lower(state, env_state, key).compile()
    return _report(compiled, time.time() - start)


def evaluation_memory(config, terrain: str, robots: int) -> dict:
    env = evaluate.eval_env(config.env_name, evaluate.eval_env_config(
        config, terrain, list(range(tiles.NUM_LEVELS)), evaluate.TRANSFER_DISTANCE, 10))
    trainer = Trainer(env, config)
    state = jax.eval_shape(trainer.init, jax.random.PRNGKey(0))
    episodes = evaluate._episodes(env, trainer.act)  # act(params, obs), as evaluate.Actor holds it
    keys = jax.eval_shape(lambda k: jax.random.split(k, robots), jax.random.PRNGKey(0))
    per_robot = jax.ShapeDtypeStruct((robots,), jnp.float32)
    push = (per_robot, per_robot, jax.ShapeDtypeStruct((robots, 3), jnp.float32))
    start = time.time()
    compiled = episodes.lower((state.normalizer, state.policy_params), keys,
                              jax.ShapeDtypeStruct((robots,), jnp.int32), push, per_robot,
                              per_robot).compile()
    return _report(compiled, time.time() - start)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--terrain", default="stones_everywhere", choices=tiles.TERRAIN_TYPES)
    parser.add_argument("--variants", default="proposed", help="configs.common.VARIANTS, e.g. tiny")
    parser.add_argument("--envs", type=int, default=4096)
    parser.add_argument("--eval-robots", type=int, default=2000)
    parser.add_argument("--out", help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    config = configs.for_terrain(args.terrain, args.variants)
    config.ppo.num_envs = args.envs
    result = dict(terrain=args.terrain, variants=args.variants, device=jax.devices()[0].device_kind,
                  jax=jax.__version__, envs=args.envs, eval_robots=args.eval_robots)
    result["iteration"] = iteration_memory(config)
    print(f"training iteration, {args.envs} robots: {result['iteration']}", flush=True)
    result["evaluation"] = evaluation_memory(config, args.terrain, args.eval_robots)
    print(f"evaluation episodes, {args.eval_robots} robots: {result['evaluation']}", flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    main()
