"""Evaluate trained policies like the paper: success vs level, vs distance, and the transfer matrix.

    python evaluate.py --ckpt DIR --terrain stones_everywhere --levels 0-9 --distance 6 --trials 1000
    python evaluate.py --ckpt DIR --terrain stones_everywhere --level 9 --distances 1,2,3,4,5,6
    python evaluate.py --transfer --ckpts se=DIR s2=DIR bb=DIR sb=DIR [--trials 200]

Success: the robot does not fall (base or thigh touching the terrain, base below the stones) and ends
its episode within `success_radius` (0.5 m, the training config's) of a target `distance` metres from
its spawn point, in a random direction on Stones-Everywhere and along the course on the other
terrains. Episodes last the training's longest episode, stretched in proportion when the distance
exceeds the training's farthest target (6 m on Stones-Everywhere: 7 s x 6 / 4.9 = 8.6 s).

Each level is tested on `--terrains` randomized tiles (10 by default, so 100 terrains over 10 levels)
with `--trials` robots per level (1000 by default, spread evenly over its tiles), all levels in one
heightfield and one batch. The policy acts deterministically (the Gaussian's mean); observation noise
and the physical randomization of training stay on, pushes are off. Writes a JSON and a PNG.

The transfer matrix (the paper's Fig. 10): for each policy and terrain type, the highest level whose
success rate over 3.5 m is at least 80 %; -1 ("<0") when even level 0 is below 80 %.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import pathlib
import time
import types

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from ml_collections import config_dict  # noqa: E402

import envs  # noqa: E402
from agents import checkpoint, runner  # noqa: E402
from agents.ppo import Trainer  # noqa: E402
from configs import common  # noqa: E402
from terrains import tiles  # noqa: E402

TRANSFER_DISTANCE = 3.5
TRANSFER_THRESHOLD = 0.8


def load_policy(ckpt_dir: str):
    """(training config, deterministic policy obs -> action) of a run's latest checkpoint."""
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
                                 mirror_observation=unused, mirror_action=unused, dt=None)
    trainer = Trainer(spec, config)
    template = runner.checkpoint_template(trainer.init(jax.random.PRNGKey(0)), meta)
    _, restored, _ = checkpoint.restore(ckpt_dir, template, step)
    policy = trainer.policy(restored["training"], deterministic=True)
    return config, lambda obs: policy(obs, None)


def eval_env_config(train_config, terrain: str, levels, distance: float, num_terrains: int):
    """The training env config, set up for a fixed-distance test on `levels` of `terrain`."""
    c = config_dict.ConfigDict(train_config.env.to_dict())
    task = c.task
    farthest = float(task.target_distance[1])
    length = float(task.episode_length[1]) * max(1.0, distance / farthest)
    c.terrain.update(name=terrain, levels=tuple(int(v) for v in levels), num_variants=num_terrains,
                     tile_size=2.0 * math.ceil(distance + 1.0))
    task.update(target_distance=(distance, distance), episode_length=(length, length),
                direction="any" if terrain not in tiles.LINEAR_TERRAINS else "x")
    c.curriculum.mode = "fixed"
    c.randomize.push.enabled = False
    return c


def success_rates(policy, train_config, terrain: str, levels, distance: float, trials: int,
                  num_terrains: int, seed: int = 0) -> dict[int, float]:
    """Success rate per level: `trials` robots on each level, one episode each."""
    env = envs.make(train_config.env_name,
                    eval_env_config(train_config, terrain, levels, distance, num_terrains))
    bands = jnp.repeat(jnp.arange(len(levels), dtype=jnp.int32), trials)
    keys = jax.random.split(jax.random.PRNGKey(seed), bands.shape[0])

    @jax.jit
    def episode(keys, bands):
        state = jax.vmap(env.reset_on_band)(keys, bands)

        def one_step(carry, _):
            state, outcome, finished = carry
            state = jax.vmap(env.step)(state, policy(state.obs))
            ended = state.done.astype(bool) & ~finished
            outcome = jnp.where(ended, state.metrics["success"], outcome)
            return (state, outcome, finished | ended), None

        init = (state, jnp.zeros(bands.shape[0]), jnp.zeros(bands.shape[0], bool))
        (_, outcome, finished), _ = jax.lax.scan(one_step, init, None,
                                                 length=env.max_episode_steps + 1)
        return outcome, finished

    outcome, finished = jax.device_get(episode(keys, bands))
    if not finished.all():
        raise RuntimeError("some episodes did not end within the episode length")
    rates = outcome.reshape(len(levels), trials).mean(axis=1)
    return {int(level): float(rate) for level, rate in zip(levels, rates)}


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


def _plot(x, series: dict, xlabel: str, title: str, out: pathlib.Path):
    fig, ax = plt.subplots(figsize=(5.5, 3.6), layout="constrained")
    for label, y in series.items():
        ax.plot(x, y, marker="o", label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.legend()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _plot_matrix(matrix: dict, policies, terrain_names, out: pathlib.Path):
    values = np.array([[matrix[p][t] for t in terrain_names] for p in policies], float)
    fig, ax = plt.subplots(figsize=(5.5, 4.2), layout="constrained")
    ax.imshow(values, cmap="viridis", vmin=-1, vmax=9)
    ax.set_xticks(range(len(terrain_names)), terrain_names, rotation=30, ha="right")
    ax.set_yticks(range(len(policies)), policies)
    ax.set_xlabel("test terrain")
    ax.set_ylabel("policy")
    for i in range(len(policies)):
        for j in range(len(terrain_names)):
            v = int(values[i, j])
            ax.text(j, i, "<0" if v < 0 else f"{v}/9", ha="center", va="center",
                    color="white" if v < 5 else "black")
    ax.set_title(f"max level crossed for {TRANSFER_DISTANCE} m with >= 80 % success", fontsize=9)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--ckpt", help="a run's checkpoint directory")
    parser.add_argument("--terrain", default="stones_everywhere", choices=tiles.TERRAIN_TYPES)
    parser.add_argument("--levels", default="0-9", help="e.g. 0-9 or 0,5,9")
    parser.add_argument("--distance", type=float, default=6.0)
    parser.add_argument("--level", type=int, default=9, help="the level for --distances")
    parser.add_argument("--distances", help="comma-separated distances: success vs distance")
    parser.add_argument("--transfer", action="store_true", help="the transferability matrix")
    parser.add_argument("--ckpts", nargs="+", default=[], help="NAME=DIR pairs for --transfer")
    parser.add_argument("--trials", type=int, default=1000, help="robots per level (or distance)")
    parser.add_argument("--terrains", type=int, default=10, help="randomized tiles per level")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results"))
    parser.add_argument("--name", default=None, help="file name stem of the outputs")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    settings = {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(args).items()}
    settings.update(date=datetime.date.today().isoformat(), device=jax.devices()[0].device_kind)
    start = time.time()

    if args.transfer:
        pairs = [p.split("=", 1) for p in args.ckpts]
        if not pairs or any(len(p) != 2 for p in pairs):
            parser.error("--transfer needs --ckpts NAME=DIR [NAME=DIR ...]")
        matrix, rates = {}, {}
        for name, directory in pairs:
            config, policy = load_policy(directory)
            matrix[name], rates[name] = {}, {}
            for terrain in tiles.TERRAIN_TYPES:
                r = success_rates(policy, config, terrain, list(range(tiles.NUM_LEVELS)),
                                  TRANSFER_DISTANCE, args.trials, args.terrains, args.seed)
                rates[name][terrain] = r
                matrix[name][terrain] = transfer_value(r)
                print(f"{name} on {terrain}: {matrix[name][terrain]} ({r})", flush=True)
        stem = args.name or "transfer"
        result = {"transfer_matrix": matrix, "success_by_level": rates, "settings": settings}
        _plot_matrix(matrix, [p[0] for p in pairs], list(tiles.TERRAIN_TYPES),
                     args.out / f"{stem}.png")
    elif args.distances:
        if not args.ckpt:
            parser.error("--distances needs --ckpt")
        config, policy = load_policy(args.ckpt)
        distances = [float(d) for d in args.distances.split(",")]
        by_distance = {}
        for d in distances:
            by_distance[str(d)] = success_rates(policy, config, args.terrain, [args.level], d,
                                                args.trials, args.terrains, args.seed)[args.level]
            print(f"distance {d} m: {by_distance[str(d)]:.3f}", flush=True)
        stem = args.name or f"success_vs_distance_{args.terrain}_level{args.level}"
        result = {"success_by_distance": by_distance, "settings": settings}
        _plot(distances, {pathlib.Path(args.ckpt).name: list(by_distance.values())},
              "distance (m)", f"{args.terrain}, level {args.level}", args.out / f"{stem}.png")
    else:
        if not args.ckpt:
            parser.error("--ckpt is required")
        config, policy = load_policy(args.ckpt)
        levels = _parse_levels(args.levels)
        by_level = success_rates(policy, config, args.terrain, levels, args.distance, args.trials,
                                 args.terrains, args.seed)
        for level, rate in by_level.items():
            print(f"level {level}: {rate:.3f}")
        stem = args.name or f"success_vs_level_{args.terrain}_{args.distance:g}m"
        result = {"success_by_level": {str(k): v for k, v in by_level.items()}, "settings": settings}
        _plot(levels, {pathlib.Path(args.ckpt).name: list(by_level.values())}, "level",
              f"{args.terrain}, {args.distance:g} m", args.out / f"{stem}.png")
    result["settings"]["seconds"] = time.time() - start
    (args.out / f"{stem}.json").write_text(json.dumps(result, indent=2))
    print(args.out / f"{stem}.json")
    return result


if __name__ == "__main__":
    main()
