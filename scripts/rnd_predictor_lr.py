"""Is the curiosity floor the predictor's learning rate? RND's predictor trained offline at several.

    python scripts/rnd_predictor_lr.py --ckpt DIR [--level 0] [--robots 128] [--distance 3]
                                       [--iterations 10] [--lrs 3e-5,1e-4,3e-4,1e-3]

In training, RND's predictor takes its Adam steps in PPO's optimizer, at PPO's adaptive learning
rate (3e-5 to 2.6e-4 in the H200 runs of `hold_ab_h200.md`, where the predictor's loss stayed
at the curiosity reward, 0.13-0.14 per step). rsl_rl trains the predictor in its own optimizer
at a fixed 1e-3. This script asks what a faster predictor would make of the same data.

It rolls out the checkpoint's sampled policy (as training acts) on `--level` for two sets of
`--robots` episodes: a training set (seed 3) and a held-out set (seed 4, other tiles, spawns
and targets). From the checkpoint's own predictor, for each learning rate, it repeats
`--iterations` times what one PPO iteration does to the predictor: `ppo.num_epochs` passes over
the training set in `ppo.num_minibatches` shuffled minibatches, one Adam step each on the mean L1
loss. After each "iteration" it prints the mean error on both sets. The held-out error is the
curiosity reward a new rollout from the same distribution would get: if it falls well below the
checkpoint's at a faster rate, the floor is the learning rate's, not the predictor's capacity.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import jax
import jax.numpy as jnp
import optax

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import envs  # noqa: E402
import evaluate  # noqa: E402
from scripts.curiosity_noise import episode_rows  # noqa: E402


def rollout_pairs(env, act, robots: int, seed: int):
    """(obs [N, O], action [N, A]) of the live steps of `robots` sampled episodes on band 0."""
    rows = episode_rows(env, act, robots, seed, lambda state, action, key: {
        "obs": state.obs, "action": action})
    alive = rows["alive"]
    return jnp.asarray(rows["obs"][alive]), jnp.asarray(rows["action"][alive])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--ckpt", required=True)
    parser.add_argument("--level", type=int, default=0)
    parser.add_argument("--robots", type=int, default=128)
    parser.add_argument("--distance", type=float, default=3.0)
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--lrs", default="3e-5,1e-4,3e-4,1e-3")
    parser.add_argument("--out", help="JSON file for the report")
    args = parser.parse_args(argv)
    config, trainer, training = evaluate.load_training(args.ckpt)
    env = envs.make(config.env_name, evaluate.eval_env_config(
        config, "stones_everywhere", [args.level], args.distance, num_terrains=4))
    # Actions as training samples them: the Gaussian's pre-squash sample (what RND reads).
    act = trainer.policy(training, deterministic=False)
    train_set = rollout_pairs(env, act, args.robots, seed=3)
    held_out = rollout_pairs(env, act, args.robots, seed=4)
    rnd_net, normalizer = trainer.rnd, training.normalizer
    target = training.rnd_target_params
    p = config.ppo

    error = jax.jit(lambda params, data: rnd_net.loss(params, target, normalizer, *data))

    def train(lr: float):
        optimizer = optax.adam(lr)
        n = train_set[0].shape[0] // p.num_minibatches * p.num_minibatches

        @jax.jit
        def one_iteration(params, opt_state, key, data):
            def epoch(carry, key):
                order = jax.random.permutation(key, data[0].shape[0])[:n]
                batches = [x[order].reshape((p.num_minibatches, -1) + x.shape[1:]) for x in data]

                def step(carry, batch):
                    params, opt_state = carry
                    grads = jax.grad(lambda q: rnd_net.loss(q, target, normalizer, *batch))(params)
                    updates, opt_state = optimizer.update(grads, opt_state, params)
                    return (optax.apply_updates(params, updates), opt_state), None

                return jax.lax.scan(step, carry, tuple(batches))[0], None

            (params, opt_state), _ = jax.lax.scan(epoch, (params, opt_state),
                                                  jax.random.split(key, p.num_epochs))
            return params, opt_state

        params = training.rnd_predictor_params
        opt_state = optimizer.init(params)
        curve = []
        for i, key in enumerate(jax.random.split(jax.random.PRNGKey(0), args.iterations)):
            params, opt_state = one_iteration(params, opt_state, key, train_set)
            curve.append({"iteration": i + 1, "train": float(error(params, train_set)),
                          "held_out": float(error(params, held_out))})
            print(f"lr {lr:g} it {i + 1}: train {curve[-1]['train']:.4f} "
                  f"held-out {curve[-1]['held_out']:.4f}", flush=True)
        return curve

    report = {"ckpt": args.ckpt, "level": args.level, "robots": args.robots,
              "distance": args.distance, "train_pairs": int(train_set[0].shape[0]),
              "held_out_pairs": int(held_out[0].shape[0]),
              "checkpoint_error": {"train": float(error(training.rnd_predictor_params, train_set)),
                                   "held_out": float(error(training.rnd_predictor_params,
                                                           held_out))},
              "by_learning_rate": {}}
    print(json.dumps(report), flush=True)
    for lr in [float(v) for v in args.lrs.split(",")]:
        report["by_learning_rate"][f"{lr:g}"] = train(lr)
    text = json.dumps(report, indent=1)
    if args.out:
        pathlib.Path(args.out).write_text(text)
    print(text)
    return report


if __name__ == "__main__":
    main()
