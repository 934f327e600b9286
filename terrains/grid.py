"""The training terrain: tiles of (level x variant) assembled into one heightfield.

Level `i` occupies the i-th band of tiles along y, variant `j` the j-th band along x, and the whole
field is centred on the world origin. Neighbouring tiles of one band share a level, so a robot that
walks over a tile border meets the same difficulty; the bands of neighbouring levels differ by one.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from terrains import tiles


@dataclasses.dataclass(frozen=True)
class TerrainGrid:
    """One heightfield made of `num_levels x num_variants` tiles.

    Attributes:
      heights: float32 [nrow, ncol] metres; rows along y, columns along x; vertex (r, c) at
        `origin + resolution * (c, r)`.
      resolution: metres between vertices.
      tile_vertices: vertices along one side of a tile.
      terrain: the terrain type of every tile.
      levels: the difficulty level (0..9) of each tile band along y.
      num_variants: tile bands along x.
      seed: the seed the grid was made from.
    """

    heights: np.ndarray
    resolution: float
    tile_vertices: int
    terrain: str
    levels: tuple[int, ...]
    num_variants: int
    seed: int

    @property
    def num_levels(self) -> int:
        return len(self.levels)

    @property
    def tile_size(self) -> float:
        return self.tile_vertices * self.resolution

    @property
    def origin(self) -> np.ndarray:
        """World (x, y) of vertex (0, 0)."""
        nrow, ncol = self.heights.shape
        return np.array([-(ncol - 1) / 2, -(nrow - 1) / 2], dtype=np.float32) * self.resolution

    def tile_centres(self) -> np.ndarray:
        """World (x, y) of every tile centre, float32 [num_levels, num_variants, 2]."""
        x = (np.arange(self.num_variants) - (self.num_variants - 1) / 2) * self.tile_size
        y = (np.arange(self.num_levels) - (self.num_levels - 1) / 2) * self.tile_size
        xx, yy = np.meshgrid(x, y)
        return np.stack([xx, yy], axis=-1).astype(np.float32)

    def tile(self, band: int, variant: int) -> np.ndarray:
        """The heights of one tile, [tile_vertices, tile_vertices]."""
        n = self.tile_vertices
        return self.heights[band * n:(band + 1) * n, variant * n:(variant + 1) * n]


def build_grid(terrain: str, *, levels: tuple[int, ...] = tuple(range(tiles.NUM_LEVELS)),
               num_variants: int = 8, tile_size: float = tiles.TILE_SIZE,
               resolution: float = tiles.RESOLUTION, seed: int = 0) -> TerrainGrid:
    """Generates the grid of `terrain` tiles, band i along y at `levels[i]`; reproducible from `seed`."""
    levels = tuple(int(level) for level in levels)
    if not levels or num_variants < 1:
        raise ValueError(f"need at least one level and variant, got {levels} x {num_variants}")
    rows = []
    for level in levels:
        rows.append(np.concatenate([
            tiles.make_tile(terrain, level, seed * 1000 + variant, tile_size=tile_size,
                            resolution=resolution)[0]
            for variant in range(num_variants)], axis=1))
    heights = np.concatenate(rows, axis=0)
    return TerrainGrid(heights=heights, resolution=resolution, tile_vertices=rows[0].shape[0],
                       terrain=terrain, levels=levels, num_variants=num_variants, seed=seed)


def flat_grid(size: float = 4.0, resolution: float = 0.04) -> TerrainGrid:
    """Flat ground at height 0, one tile: for physics tests and quick experiments."""
    n = int(round(size / resolution))
    return TerrainGrid(heights=np.zeros((n, n), np.float32), resolution=resolution, tile_vertices=n,
                       terrain="flat", levels=(0,), num_variants=1, seed=0)
