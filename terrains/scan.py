"""Terrain heights in JAX, read from the heightfield array (MJX cannot ray-cast heightfields).

`height_at` interpolates on the same two triangles per cell that MuJoCo and MJX collide with (the
diagonal joins vertex (r, c) to (r + 1, c + 1)), so it agrees with `mujoco.mj_ray` cast straight down.
Outside the field there is no ground: the height is `tiles.PIT_DEPTH` below zero, like a pit.

`height_scan` is the paper's exteroception: a 25 x 16 grid of points 7 cm apart, centred on the base
and aligned with its yaw (25 along the base's x axis, 16 along y), flattened x-major (index
`ix * 16 + iy`), with an optional drift of the whole grid (the "heightmap scan drift" randomization).
The grid is symmetric about the base in x and in y, so mirroring it is flipping its axes.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from terrains import tiles

SCAN_SHAPE = (25, 16)  # points along the base's x and y axes
SCAN_SPACING = 0.07  # m


class HeightMap(NamedTuple):
    """A heightfield as JAX arrays: heights [nrow, ncol] (rows along y) and the world xy of vertex 0."""

    heights: jax.Array
    origin: jax.Array
    resolution: float

    @classmethod
    def from_grid(cls, grid) -> "HeightMap":
        return cls(jnp.asarray(grid.heights), jnp.asarray(grid.origin), float(grid.resolution))


def height_at(hmap: HeightMap, xy: jax.Array) -> jax.Array:
    """Terrain height under world points.

    Args:
      hmap: the heightfield.
      xy: [..., 2] world x, y.

    Returns:
      [...] heights in metres; `-PIT_DEPTH` outside the field.
    """
    nrow, ncol = hmap.heights.shape
    uv = (xy - hmap.origin) / hmap.resolution
    u, v = uv[..., 0], uv[..., 1]
    c = jnp.clip(jnp.floor(u), 0, ncol - 2).astype(jnp.int32)
    r = jnp.clip(jnp.floor(v), 0, nrow - 2).astype(jnp.int32)
    fu = jnp.clip(u - c, 0.0, 1.0)
    fv = jnp.clip(v - r, 0.0, 1.0)
    h = hmap.heights
    h00, h10 = h[r, c], h[r, c + 1]
    h01, h11 = h[r + 1, c], h[r + 1, c + 1]
    lower = h00 + fu * (h10 - h00) + fv * (h11 - h10)  # triangle (r,c), (r,c+1), (r+1,c+1)
    upper = h00 + fv * (h01 - h00) + fu * (h11 - h01)  # triangle (r,c), (r+1,c), (r+1,c+1)
    height = jnp.where(fu >= fv, lower, upper)
    inside = (u >= 0) & (u <= ncol - 1) & (v >= 0) & (v <= nrow - 1)
    return jnp.where(inside, height, -tiles.PIT_DEPTH)


def scan_offsets() -> np.ndarray:
    """The scan points in the base's yaw frame, float32 [25 * 16, 2], x-major."""
    nx, ny = SCAN_SHAPE
    x = (np.arange(nx) - (nx - 1) / 2) * SCAN_SPACING
    y = (np.arange(ny) - (ny - 1) / 2) * SCAN_SPACING
    xx, yy = np.meshgrid(x, y, indexing="ij")
    return np.stack([xx.ravel(), yy.ravel()], axis=-1).astype(np.float32)


def scan_points(base_xy: jax.Array, yaw: jax.Array, drift_xy: jax.Array | None = None) -> jax.Array:
    """World xy of the scan points: [..., 2] base position and [...] yaw -> [..., 400, 2]."""
    offsets = jnp.asarray(scan_offsets())
    cos, sin = jnp.cos(yaw)[..., None], jnp.sin(yaw)[..., None]
    world = jnp.stack([cos * offsets[:, 0] - sin * offsets[:, 1],
                       sin * offsets[:, 0] + cos * offsets[:, 1]], axis=-1)
    points = base_xy[..., None, :] + world
    if drift_xy is not None:
        points = points + drift_xy[..., None, :]
    return points


def height_scan(hmap: HeightMap, base_xy: jax.Array, yaw: jax.Array,
                drift_xy: jax.Array | None = None) -> jax.Array:
    """Terrain heights at the scan points, [..., 400] metres (world z, not yet relative to the base)."""
    return height_at(hmap, scan_points(base_xy, yaw, drift_xy))
