"""Draws each terrain type at levels 0, 5 and 9, like the paper's terrain figure.

    python -m terrains.show [--out results/terrains.png] [--seed 0] [--crop 6]
"""

from __future__ import annotations

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from terrains import tiles  # noqa: E402

TITLES = {"stones_everywhere": "Stones-Everywhere", "stones_2rows": "Stones-2Rows",
          "balance_beams": "Balance-Beams", "stepping_beams": "Stepping-Beams"}


def draw(out: pathlib.Path, seed: int = 0, crop: float = 6.0, levels=(0, 5, 9)) -> pathlib.Path:
    """Writes a PNG of every terrain type (rows) at `levels` (columns), the central `crop` metres."""
    fig, axes = plt.subplots(len(tiles.TERRAIN_TYPES), len(levels),
                             figsize=(3.0 * len(levels) + 1.0, 3.0 * len(tiles.TERRAIN_TYPES)),
                             layout="constrained")
    cmap = matplotlib.colormaps["viridis"].with_extremes(under="black")
    for row, name in enumerate(tiles.TERRAIN_TYPES):
        for col, level in enumerate(levels):
            heights, res = tiles.make_tile(name, level, seed)
            n = heights.shape[0]
            keep = int(round(crop / res / 2))
            view = heights[n // 2 - keep:n // 2 + keep, n // 2 - keep:n // 2 + keep]
            ax = axes[row, col]
            image = ax.imshow(view, origin="lower", cmap=cmap, vmin=-0.12, vmax=0.22,
                              extent=[-crop / 2, crop / 2, -crop / 2, crop / 2])
            ax.set_title(f"{TITLES[name]}, level {level}\npit {100 * tiles.sparsity(view):.1f} %",
                         fontsize=9)
            ax.tick_params(labelsize=7)
    fig.colorbar(image, ax=axes, shrink=0.6, label="height (m); black: pit, 1 m deep")
    fig.suptitle(f"Terrain tiles (central {crop:g} m of {tiles.TILE_SIZE:g} m, seed {seed})")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results/terrains.png"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--crop", type=float, default=6.0, help="metres of the tile centre to show")
    args = parser.parse_args()
    print(draw(args.out, args.seed, args.crop))


if __name__ == "__main__":
    main()
