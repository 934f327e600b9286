"""Risky terrains: tiles (numpy), the training grid (one MuJoCo heightfield), height scans (JAX)."""

from terrains.grid import TerrainGrid, build_grid, flat_grid
from terrains.tiles import NUM_LEVELS, TERRAIN_TYPES, make_tile, sparsity

__all__ = ["NUM_LEVELS", "TERRAIN_TYPES", "TerrainGrid", "build_grid", "flat_grid", "make_tile",
           "sparsity"]
