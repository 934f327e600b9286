"""Training outcomes summed over the episodes that ended in a window of iterations, overall and per
terrain level: the read-out behind the tables of the A/B records in `results/`.

    python scripts/window_stats.py FIRST-LAST METRICS [METRICS ...]           # overall
    python scripts/window_stats.py FIRST-LAST METRICS [METRICS ...] --levels  # and per level

METRICS is a run directory or its metrics.jsonl(.gz). Each iteration's episode means are weighted
by the episodes that ended in it, so a window's figure is over episodes, not iterations. The
overall line also gives the binomial standard error of the success rate.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from plot_training import _weighted_mean, read_metrics  # noqa: E402  (read_metrics drops repeats)

EPISODE_KEYS = ("success", "arrived", "fell", "distance_ratio", "move_in_direction")
LEVEL_KEYS = ("success", "arrived", "fell", "distance_ratio")


def parse_window(text: str) -> tuple[int, int]:
    try:
        first, last = map(int, text.split("-"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a window is FIRST-LAST, e.g. 1124-1198, not {text!r}")
    if first > last:
        raise argparse.ArgumentTypeError(f"window {text!r} ends before it starts")
    return first, last


def window_rows(path: pathlib.Path, first: int, last: int) -> list[dict]:
    try:
        rows = [r for r in read_metrics(path) if first <= r["iteration"] <= last]
    except (FileNotFoundError, ValueError) as error:
        raise SystemExit(str(error))
    if not rows:
        raise SystemExit(f"{path} has no iterations in {first}-{last}")
    return rows


def overall(rows: list[dict]) -> dict:
    """Episode-weighted means of EPISODE_KEYS, the episode and success counts, and the success
    rate's standard error."""
    episodes = sum(r["episodes"] for r in rows)
    if episodes == 0:
        return {"episodes": 0}
    means = {k: _weighted_mean([(r[f"episode/{k}"], r["episodes"]) for r in rows])
             for k in EPISODE_KEYS}
    success = means["success"]
    return {"episodes": int(round(episodes)), "successes": int(round(success * episodes)),
            "success_se": math.sqrt(success * (1 - success) / episodes), **means}


def per_level(rows: list[dict]) -> dict:
    """Per level (arrays over the levels): episodes, the episode-weighted LEVEL_KEYS, and the share
    of robots on each level after the window's last iteration."""
    episodes = np.sum([r["level/episodes"] for r in rows], axis=0)
    result = {"episodes": episodes.astype(int).tolist()}
    for key in LEVEL_KEYS:
        summed = np.sum([np.nan_to_num(r[f"level/{key}"]) * r["level/episodes"] for r in rows],
                        axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            result[key] = np.round(summed / episodes, 3).tolist()
    result["share_at_end"] = np.round(rows[-1]["level/histogram"], 3).tolist()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("window", type=parse_window, help="FIRST-LAST iterations, inclusive")
    parser.add_argument("metrics", type=pathlib.Path, nargs="+")
    parser.add_argument("--levels", action="store_true", help="also print the per-level sums")
    args = parser.parse_args()
    first, last = args.window
    for path in args.metrics:
        rows = window_rows(path, first, last)
        summary = overall(rows)
        print(f"{path} {first}-{last}: " + " ".join(
            f"{k} {v}" if isinstance(v, int) else f"{k} {v:.4f}" for k, v in summary.items()))
        if args.levels:
            for key, values in per_level(rows).items():
                print(f"  {key:>14} {values}")


if __name__ == "__main__":
    main()
