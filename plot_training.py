"""Training curves from runs' `metrics.jsonl`: one PNG, one panel per quantity, one line per run.

    python plot_training.py --runs runs/generalist --out results/generalist_curves.png
    python plot_training.py --runs runs/bb runs/bb_scratch --labels finetuned scratch \\
        --out results/bb_finetune_vs_scratch.png

Panels (x: env steps): extrinsic reward per step, RND reward per step, episode return, mean and
max terrain level, success rate, episode length, falls, remaining distance ratio, training
throughput. A quantity a run did not log (e.g. the level of a flat-ground run) is left out of that
run's panel.
"""

from __future__ import annotations

import argparse
import gzip
import json
import pathlib
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# (title, [(metric, line style)]) per panel.
PANELS = (
    ("extrinsic reward / step", [("reward/extrinsic_per_step", "-")]),
    ("RND reward / step", [("reward/intrinsic_per_step", "-")]),
    ("episode return", [("episode/return", "-")]),
    ("terrain level (mean, max dashed)", [("level/mean", "-"), ("level/max", "--")]),
    ("success (arrived at some step dashed)",
     [("episode/success", "-"), ("episode/arrived", "--")]),
    ("episode length [s]", [("episode/episode_time", "-")]),
    ("falls (share of ended episodes)", [("episode/fell", "-")]),
    ("remaining / start distance", [("episode/distance_ratio", "-")]),
    ("env-steps / s", [("steps_per_second", "-")]),
)


def read_metrics(run: pathlib.Path) -> list[dict]:
    """The records of `run`'s metrics.jsonl (a run directory or the file itself, which may be
    gzipped: `results/` keeps the long logs as `.jsonl.gz`)."""
    path = run / "metrics.jsonl" if run.is_dir() else run
    if not path.exists():
        raise FileNotFoundError(f"no metrics file at {path} (is {run} a run directory?)")
    text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
    records = [json.loads(line) for line in text.splitlines() if line.strip()]
    if not records:
        raise ValueError(f"{path} holds no records yet")
    # A resumed run may repeat iterations after its last checkpoint: the later record wins.
    by_iteration = {r["iteration"]: r for r in records}
    return [by_iteration[i] for i in sorted(by_iteration)]


def run_label(run: pathlib.Path) -> str:
    """A run's name in the legend: a run directory's own; for a metrics file, its stem before
    `metrics.jsonl[.gz]` (results/rnd_weight50_cpu_metrics.jsonl.gz: "rnd_weight50_cpu"), or its
    folder's name when that is all the file is called (a workdir's metrics.jsonl)."""
    if run.is_dir():
        return run.name
    stem = re.sub(r"[_-]?metrics\.jsonl(\.gz)?$", "", run.name)
    return stem or run.resolve().parent.name


# (column, metric) of `--table`; episode metrics are means over the ended episodes.
TABLE = (("distance ratio", "episode/distance_ratio"), ("success", "episode/success"),
         ("arrived", "episode/arrived"), ("falls", "episode/fell"),
         ("episode [s]", "episode/episode_time"),
         ("position tracking", "episode/position_tracking"),
         ("heading tracking", "episode/heading_tracking"),
         ("Move in Direction", "episode/move_in_direction"), ("Don't wait", "episode/dont_wait"),
         ("action std", "action_std"), ("return", "episode/return"), ("level mean", "level/mean"),
         ("level max", "level/max"), ("env-steps/s", "steps_per_second"))
# (column, metric) of `--table` on the lowest level's ended episodes (the per-level metrics).
LEVEL0_TABLE = (("level-0 distance ratio", "level/distance_ratio"),
                ("level-0 success", "level/success"), ("level-0 arrived", "level/arrived"),
                ("level-0 falls", "level/fell"))


def _weighted_mean(pairs: list[tuple[float, float]]) -> float:
    """Mean of the (value, weight) pairs' values by their weights; NaN when they weigh nothing."""
    weight = sum(w for _, w in pairs)
    return sum(v * w for v, w in pairs) / weight if weight else float("nan")


def level0_mean(records: list[dict], metric: str) -> float:
    """A per-level metric's (`level/...`) mean on level 0 over `records`, weighted by the episodes
    that ended there; NaN when none did."""
    return _weighted_mean([(r[metric][0], r["level/episodes"][0]) for r in records
                           if metric in r and r["level/episodes"][0] > 0])


def table(records: list[dict], window: int) -> str:
    """A markdown table of `TABLE`'s metrics per `window` consecutive iterations: episode metrics
    weighted by each iteration's ended episodes (an iteration that ended none counts for none),
    the others plain means; the last column is the share of the robots above level 0 at the
    window's end."""
    columns = TABLE + LEVEL0_TABLE
    lines = ["| iterations | " + " | ".join(name for name, _ in columns) + " | above level 0 |",
             "| --- " * (len(columns) + 2) + "|"]
    for start in range(0, len(records), window):
        chunk = records[start:start + window]
        cells = []
        for _, metric in TABLE:
            value = _weighted_mean([(r[metric], r.get("episodes", 1.0)
                                     if metric.startswith("episode/") else 1.0)
                                    for r in chunk if metric in r])
            cells.append(f"{value:,.0f}" if metric == "steps_per_second" else f"{value:.3f}")
        for _, metric in LEVEL0_TABLE:
            value = level0_mean(chunk, metric)
            cells.append("-" if value != value else f"{value:.3f}")
        histogram = chunk[-1].get("level/histogram")
        above = f"{1.0 - histogram[0]:.3f}" if histogram else "-"
        lines.append(f"| {chunk[0]['iteration']}-{chunk[-1]['iteration']} | "
                     + " | ".join(cells) + f" | {above} |")
    return "\n".join(lines)


def plot(runs: list[pathlib.Path], labels: list[str], out: pathlib.Path) -> pathlib.Path:
    data = [read_metrics(run) for run in runs]
    columns = 3
    rows = -(-len(PANELS) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 3 * rows), squeeze=False)
    for ax, (title, series) in zip(axes.flat, PANELS):
        for i, (records, label) in enumerate(zip(data, labels)):
            for metric, style in series:
                points = [(r["env_steps"], r[metric]) for r in records if metric in r]
                if points:
                    x, y = zip(*points)
                    ax.plot([v / 1e6 for v in x], y, style, color=f"C{i}",
                            label=label if style == "-" else None)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("env steps [M]")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(PANELS):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None) -> pathlib.Path:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=pathlib.Path, nargs="+", required=True,
                        help="run directories (or metrics.jsonl files)")
    parser.add_argument("--labels", nargs="+", help="one per run (default: run_label of each)")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results/curves.png"))
    parser.add_argument("--table", type=int, metavar="ITERATIONS",
                        help="also print each run's means per this many iterations (markdown)")
    args = parser.parse_args(argv)
    labels = args.labels or [run_label(run) for run in args.runs]
    if len(labels) != len(args.runs):
        parser.error(f"{len(labels)} labels for {len(args.runs)} runs")
    out = plot(args.runs, labels, args.out)
    if args.table:
        for run, label in zip(args.runs, labels):
            print(f"{label}:\n{table(read_metrics(run), args.table)}\n")
    print(out)
    return out


if __name__ == "__main__":
    main()
