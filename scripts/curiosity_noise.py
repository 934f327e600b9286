"""How much of the curiosity reward is the observation noise's: RND error on noisy against clean inputs.

    python scripts/curiosity_noise.py --ckpt DIR [--terrain flat|stones_everywhere] [--level 0]
                                      [--robots 64] [--distance 2] [--draws 8] [--seed 3]
                                      [--out FILE]

One episode per robot as `gait_check.py` runs them (the policy's mean action, the env's noise
and physics randomization on). At every control step the RND error the checkpoint's own networks
give is computed on

  - the observation training feeds RND (`noisy`: the env's uniform noise added),
  - the same state observed without the noise (`clean`: the same scan drift, no noise),
  - `--draws` more noise draws of the same state, which split the noisy reward's spread into the
    part that depends on the state (the spread over states of its mean over draws) and the part
    that is the draw's (the mean over states of its spread over draws).

If most of the spread is the draw's, curiosity pays for the noise, not for novel states.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import jax
import jax.numpy as jnp
import numpy as np
from ml_collections import config_dict

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import envs  # noqa: E402
import evaluate  # noqa: E402


def episode_rows(env, act, robots: int, seed: int, record) -> dict:
    """One episode per robot on tile band 0, `act(obs [B, O], key) -> action [B, A]`: the dict
    `record(state, action, key)` of each control step before it is taken, stacked [T, B, ...],
    with "alive" [T, B] (the robot has not fallen before the step), on the host."""
    @jax.jit
    def episode(keys):
        state = jax.vmap(env.reset_on_band, in_axes=(0, None))(keys, jnp.int32(0))

        def one_step(carry, key):
            state, alive = carry
            action = act(state.obs, key)
            row = dict(record(state, action, key), alive=alive)
            state = jax.vmap(env.step)(state, action)
            return (state, alive & (state.done == 0)), row

        keys = jax.random.split(jax.random.fold_in(keys[0], 1), env.max_episode_steps - 1)
        return jax.lax.scan(one_step, (state, jnp.ones(robots, bool)), keys)[1]

    return jax.device_get(episode(jax.random.split(jax.random.PRNGKey(seed), robots)))


def noise_split(per_draw: np.ndarray, mask: np.ndarray) -> dict:
    """per_draw [D, T, B] rewards of D noise draws of each state, mask [T, B] the states counted:
    the mean, the spread over states of the per-state mean and the mean per-state spread over draws."""
    per_state = per_draw[:, mask]  # [D, N]
    return {"mean": float(per_state.mean()),
            "std_over_states_of_mean": float(per_state.mean(axis=0).std()),
            "std_over_draws_mean": float(per_state.std(axis=0).mean())}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    evaluate.add_readout_arguments(parser, robots=64, distance=2.0, seed=3)
    parser.add_argument("--draws", type=int, default=8)
    parser.add_argument("--out", help="JSON file for the report")
    args = parser.parse_args(argv)
    config, trainer, training = evaluate.load_training(args.ckpt)
    act = trainer.policy(training, deterministic=True)
    env_config = evaluate.eval_env_config(config, args.terrain, [args.level], args.distance,
                                          num_terrains=2)
    env = envs.make(config.env_name, env_config)
    clean_config = config_dict.ConfigDict(env_config.to_dict())
    clean_config.noise.enabled = False
    clean = envs.make(config.env_name, clean_config)
    reward = jax.vmap(lambda o, a: trainer.intrinsic_reward(training, o, a))

    def record(state, action, key):
        draw_keys = jax.random.split(key, (args.draws, args.robots))
        redrawn = jax.vmap(lambda k: jax.vmap(env._observe)(
            state.pipeline_state, state.info, k))(draw_keys)  # [D, B, O]
        clean_obs = jax.vmap(clean._observe)(state.pipeline_state, state.info, draw_keys[0])
        return {"noisy": reward(state.obs, action), "clean": reward(clean_obs, action),
                "redrawn": jax.vmap(lambda o: reward(o, action))(redrawn)}

    rows = episode_rows(env, act, args.robots, args.seed, record)
    alive = np.asarray(rows["alive"])
    noisy, clean_reward = np.asarray(rows["noisy"]), np.asarray(rows["clean"])
    redrawn = np.moveaxis(np.asarray(rows["redrawn"]), 1, 0)  # [D, T, B]
    report = {"ckpt": args.ckpt, "terrain": args.terrain, "level": args.level,
              "distance": args.distance, "robots": args.robots, "seed": args.seed,
              "draws": args.draws, "states": int(alive.sum()),
              "noisy_mean": float(noisy[alive].mean()), "noisy_std": float(noisy[alive].std()),
              "clean_mean": float(clean_reward[alive].mean()),
              "clean_std": float(clean_reward[alive].std()),
              "redrawn": noise_split(redrawn, alive)}
    text = json.dumps(report, indent=1)
    if args.out:
        pathlib.Path(args.out).write_text(text + "\n")
    print(text)
    return report


if __name__ == "__main__":
    main()
