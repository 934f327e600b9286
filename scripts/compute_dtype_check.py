"""How far a checkpoint's actor and critic move when their hidden layers run in bfloat16.

    JAX_PLATFORMS=cpu python scripts/compute_dtype_check.py --ckpt checkpoints/generalist \
        --level 0 --robots 64 --distance 2 --out results/compute_dtype_check.json

Rolls one episode of the checkpoint's deterministic float32 policy on one level and, on every
observation it met, evaluates the actor and critic as configured (`ppo.compute_dtype`
"float32") and with "bfloat16" (agents/networks.py). Reports the action means' difference in
units of the action std, the KL between the two Gaussians, the values' difference beside the
values' spread, and the same for the policy's 4x mirrored copies, which the learning step also
evaluates. What `ppo.compute_dtype=bfloat16` changes for a policy of this checkpoint, before
training with it.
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

import envs  # noqa: E402
import evaluate  # noqa: E402
from agents import networks  # noqa: E402
from scripts.curiosity_noise import episode_rows  # noqa: E402


def distortion(exact: tuple, fast: tuple) -> dict:
    """Summary of two networks' outputs on the same observations: `exact` and `fast` are
    ((mean [N, A], std [N, A]), value [N])."""
    (mean, std), value = exact
    (mean_fast, std_fast), value_fast = fast
    z = np.abs(mean_fast - mean) / std
    var, var_fast = std ** 2, std_fast ** 2
    kl = 0.5 * np.sum(np.log(var_fast / var) + (var + (mean - mean_fast) ** 2) / var_fast - 1.0,
                      axis=-1)
    dv = np.abs(value_fast - value)
    return {"samples": int(mean.shape[0]),
            "mean_abs_diff_over_std": {"median": float(np.median(z)),
                                       "p99": float(np.quantile(z, 0.99)),
                                       "max": float(z.max())},
            "kl": {"mean": float(kl.mean()), "p99": float(np.quantile(kl, 0.99)),
                   "max": float(kl.max())},
            "value_abs_diff": {"median": float(np.median(dv)), "p99": float(np.quantile(dv, 0.99)),
                               "max": float(dv.max())},
            "value_std": float(value.std()), "action_std": float(std.mean())}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    evaluate.add_readout_arguments(parser, robots=64, distance=2.0, seed=0)
    parser.add_argument("--out", help="JSON file")
    args = parser.parse_args(argv)

    config, trainer, training = evaluate.load_training(args.ckpt)
    env = envs.make(config.env_name, evaluate.eval_env_config(
        config, args.terrain, [args.level], args.distance, num_terrains=2))
    act = trainer.policy(training, deterministic=True)
    rows = episode_rows(env, act, args.robots, args.seed,
                        lambda state, action, key: {"obs": state.obs})
    obs = jnp.asarray(rows["obs"][rows["alive"]])  # until each robot's episode ends
    mirrored = jnp.concatenate([env.mirror_observation(obs, kind)
                                for kind in config.augment.mirrors])

    fast_config = config.ppo.copy_and_resolve_references()
    fast_config.compute_dtype = "bfloat16"
    fast = networks.make_ppo_networks(env.observation_size, env.action_size, fast_config)

    def outputs(nets, o):
        mean, std = nets.policy_network.apply(training.normalizer, training.policy_params, o)
        std = jnp.broadcast_to(std, mean.shape)
        value = nets.value_network.apply(training.normalizer, training.value_params, o)
        return jax.device_get(((mean, std), value))

    report = {"ckpt": args.ckpt, "terrain": args.terrain, "level": args.level,
              "robots": args.robots, "distance": args.distance, "seed": args.seed,
              "compute_dtype_reference": networks.resolve_compute_dtype(config.ppo.compute_dtype),
              "platform": jax.default_backend()}
    for name, o in (("observed", obs), ("mirrored", mirrored)):
        report[name] = distortion(outputs(trainer.networks, o), outputs(fast, o))
    print(json.dumps(report, indent=1))
    if args.out:
        pathlib.Path(args.out).write_text(json.dumps(report, indent=1) + "\n")
    return report


if __name__ == "__main__":
    main()
