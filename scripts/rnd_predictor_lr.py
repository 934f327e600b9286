"""Is the curiosity floor the predictor's learning rate, or its size? RND's predictor trained offline.

    python scripts/rnd_predictor_lr.py --ckpt DIR [--level 0] [--robots 128] [--distance 3]
                                       [--iterations 10] [--lrs 3e-5,1e-4,3e-4,1e-3]
                                       [--fresh 128x128,512x512] [--rollouts 1] [--out FILE]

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

`--fresh` asks the capacity question instead: predictors of the given hidden sizes, freshly
initialised (the checkpoint's target, normalizer and data), trained at each rate of `--lrs`. If a
wider one ends with a clearly lower held-out error than one of the checkpoint's size on the same
data, the (128, 128) predictor is too small for its (256, 256) target. `--rollouts K` draws K
training sets (seeds 3, 10, 11, ...) and trains each iteration on the next, as training sees a
new rollout each iteration, so that a predictor cannot just memorise one set.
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
from agents import rnd  # noqa: E402
from scripts.curiosity_noise import episode_rows  # noqa: E402


def rollout_pairs(env, act, robots: int, seed: int):
    """(obs [N, O], action [N, A]) of the live steps of `robots` sampled episodes on band 0."""
    rows = episode_rows(env, act, robots, seed, lambda state, action, key: {
        "obs": state.obs, "action": action})
    alive = rows["alive"]
    return jnp.asarray(rows["obs"][alive]), jnp.asarray(rows["action"][alive])


def hidden_sizes(text: str) -> tuple[int, ...]:
    """"512x512" -> (512, 512)."""
    try:
        sizes = tuple(int(v) for v in text.split("x"))
    except ValueError:
        sizes = ()
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"hidden sizes like 512x512, not {text!r}")
    return sizes


def training_seeds(rollouts: int) -> list[int]:
    """The seeds of the training sets: 3 first (the held-out set is seed 4), then 10, 11, ..."""
    return [3] + [10 + i for i in range(rollouts - 1)]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--ckpt", required=True)
    parser.add_argument("--level", type=int, default=0)
    parser.add_argument("--robots", type=int, default=128)
    parser.add_argument("--distance", type=float, default=3.0)
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--lrs", default="3e-5,1e-4,3e-4,1e-3")
    parser.add_argument("--fresh", type=lambda t: [hidden_sizes(v) for v in t.split(",")],
                        help="train fresh predictors of these hidden sizes (e.g. 128x128,512x512) "
                             "instead of the checkpoint's")
    parser.add_argument("--rollouts", type=int, default=1,
                        help="training sets, one per iteration in turn")
    parser.add_argument("--out", help="JSON file for the report")
    args = parser.parse_args(argv)
    if args.rollouts < 1:
        parser.error(f"--rollouts must be at least 1, not {args.rollouts}")
    config, trainer, training = evaluate.load_training(args.ckpt)
    env = envs.make(config.env_name, evaluate.eval_env_config(
        config, "stones_everywhere", [args.level], args.distance, num_terrains=4))
    # Actions as training samples them: the Gaussian's pre-squash sample (what RND reads).
    act = trainer.policy(training, deterministic=False)
    train_sets = [rollout_pairs(env, act, args.robots, seed=seed)
                  for seed in training_seeds(args.rollouts)]
    # One length for all, so that the jitted iteration compiles once.
    shortest = min(data[0].shape[0] for data in train_sets)
    train_sets = [tuple(x[:shortest] for x in data) for data in train_sets]
    held_out = rollout_pairs(env, act, args.robots, seed=4)
    rnd_net, normalizer = trainer.rnd, training.normalizer
    target = training.rnd_target_params
    p = config.ppo

    def train(lr: float, net, params):
        """The errors on the first training set and the held-out set after each iteration."""
        optimizer = optax.adam(lr)
        error = jax.jit(lambda params, data: net.loss(params, target, normalizer, *data))

        @jax.jit
        def one_iteration(params, opt_state, key, data):
            n = data[0].shape[0] // p.num_minibatches * p.num_minibatches

            def epoch(carry, key):
                order = jax.random.permutation(key, data[0].shape[0])[:n]
                batches = [x[order].reshape((p.num_minibatches, -1) + x.shape[1:]) for x in data]

                def step(carry, batch):
                    params, opt_state = carry
                    grads = jax.grad(lambda q: net.loss(q, target, normalizer, *batch))(params)
                    updates, opt_state = optimizer.update(grads, opt_state, params)
                    return (optax.apply_updates(params, updates), opt_state), None

                return jax.lax.scan(step, carry, tuple(batches))[0], None

            (params, opt_state), _ = jax.lax.scan(epoch, (params, opt_state),
                                                  jax.random.split(key, p.num_epochs))
            return params, opt_state

        opt_state = optimizer.init(params)
        curve = []
        for i, key in enumerate(jax.random.split(jax.random.PRNGKey(0), args.iterations)):
            params, opt_state = one_iteration(params, opt_state, key,
                                              train_sets[i % len(train_sets)])
            curve.append({"iteration": i + 1, "train": float(error(params, train_sets[0])),
                          "held_out": float(error(params, held_out))})
            print(f"lr {lr:g} it {i + 1}: train {curve[-1]['train']:.4f} "
                  f"held-out {curve[-1]['held_out']:.4f}", flush=True)
        return curve

    checkpoint_error = jax.jit(lambda data: rnd_net.loss(training.rnd_predictor_params, target,
                                                         normalizer, *data))

    @jax.jit
    def constant_error(data):
        """The error of the best constant predictor (each output's median on `data`): the scale
        against which a predictor's error says how much of the target it has learned."""
        outputs = rnd_net.target.apply(target, rnd_net.inputs(normalizer, *data))
        return jnp.mean(jnp.abs(outputs - jnp.median(outputs, axis=0)))

    report = {"ckpt": args.ckpt, "level": args.level, "robots": args.robots,
              "distance": args.distance, "rollouts": args.rollouts,
              "train_pairs": [int(data[0].shape[0]) for data in train_sets],
              "held_out_pairs": int(held_out[0].shape[0]),
              "checkpoint_error": {"train": float(checkpoint_error(train_sets[0])),
                                   "held_out": float(checkpoint_error(held_out))},
              "constant_error": {"train": float(constant_error(train_sets[0])),
                                 "held_out": float(constant_error(held_out))}}
    print(json.dumps(report), flush=True)
    lrs = [float(v) for v in args.lrs.split(",")]
    if args.fresh is None:
        report["by_learning_rate"] = {f"{lr:g}": train(lr, rnd_net, training.rnd_predictor_params)
                                      for lr in lrs}
    else:
        report["fresh"] = {}
        for sizes in args.fresh:
            net = rnd.RND(env.observation_size, env.action_size, sizes,
                          config.rnd.target_hidden_sizes, config.rnd.output_size)
            init = net.predictor.init(jax.random.PRNGKey(1), jnp.zeros((1, net.input_size)))
            name = "x".join(map(str, sizes))
            print(f"fresh predictor {name}", flush=True)
            report["fresh"][name] = {f"{lr:g}": train(lr, net, init) for lr in lrs}
    text = json.dumps(report, indent=1)
    if args.out:
        pathlib.Path(args.out).write_text(text)
    print(text)
    return report


if __name__ == "__main__":
    main()
