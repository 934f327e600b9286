"""What tells standing, falling and walking apart, per A/B arm: the mean over each run's last 20
iterations (episode metrics, and on level 0 weighted by its episodes). Printed by device_ab.sh and
device_arms.sh on the GPU machine.

    python scripts/arm_summary.py WORK [NAME ...]   # runs WORK/NAME; without names every run in WORK
"""

from __future__ import annotations

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from plot_training import level0_mean, read_metrics  # noqa: E402  (read_metrics drops repeats)

KEYS = ("episode/distance_ratio", "episode/success", "episode/arrived", "episode/fell",
        "episode/episode_time", "episode/return", "episode/position_tracking",
        "episode/stand_still", "episode/move_in_direction", "level/mean", "action_std",
        "reward/intrinsic_per_step")
LEVEL0_KEYS = ("level/distance_ratio", "level/success", "level/arrived", "level/fell")


def main(work: pathlib.Path, names: list[str]) -> None:
    runs = ([work / name for name in names] if names
            else sorted(p.parent for p in work.glob("*/metrics.jsonl")))
    for run in runs:
        try:
            rows = read_metrics(run)[-20:]
        except (ValueError, FileNotFoundError) as error:  # the run stopped before its first iteration
            print(f"{run.name:>12} {error}")
            continue
        means = {k.split("/")[-1]: sum(r.get(k, float("nan")) for r in rows) / len(rows)
                 for k in KEYS}
        for k in LEVEL0_KEYS:
            means["level0_" + k.split("/")[-1]] = level0_mean(rows, k)
        print(f"{run.name:>12} it {rows[-1]['iteration']:>5} {rows[-1]['env_steps'] / 1e6:6.1f}M "
              "steps " + " ".join(f"{k} {v:.3f}" for k, v in means.items()))


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]), sys.argv[2:])
