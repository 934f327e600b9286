"""Sphere-heightfield contacts against the heightfield's surface, in place of MJX's prism test.

MJX collides a sphere with a heightfield cell by cell, each cell two triangular prisms (the surface
triangle over a flat bottom), and tests the sphere against each prism by its face normals only. Where
a stone meets a pit, the cell between them is a prism 2 cm wide whose top triangle is almost vertical
(1 m down over 2 cm), and that test goes wrong in two ways:

- a sphere near such a prism is separated from it by no face normal, even 30 cm above it, and its
  closest point is then measured to the nearest edge of the face, with a sign taken from the side of
  the heightfield frame's origin the point lies on, not from the prism: contacts up to a metre deep
  for a foot 1-2 cm inside a pit wall (then speeds above 100 m/s, the simulation blow-ups:
  `results/blowups_cpu.md`), and phantom contacts for knee spheres that stand 30 cm above a stone's
  edge (in a quarter of the robot-steps of a level-0 episode with `sim.knee_collision=True`,
  `results/hfield_contacts_cpu.md`), each at the depth bound with a horizontal normal;
- a contact's normal without an upward component is replaced by the top face's.

`sphere_heightfield` collides the sphere with the surface itself: the two triangles of every cell
under the sphere, each contact at the closest point of a triangle to the sphere's centre, its normal
from that point to the centre (a wall's contact pushes horizontally, as a wall does). A centre above
the surface penetrates by the radius less that distance; a centre under the surface (inside a wall
or a stone) gets one contact at the nearest surface point, at a depth of the radius, the most a
centre outside could have (a deeper one only launches the sphere). As in MJX, the contacts kept are
those within 1 mm of the deepest, spread over the contact patch: up to four in MJX, up to
`sim.sphere_contacts` here (2 by default: every slot is solver rows whether it touches or not, and
two hold the robot as four do, `results/sphere_contacts_cpu.md`).

`use("surface")` puts it in MJX's collider table, so it holds for every MJX model in the process
(`use("mjx")` MJX's own, `use("bounded_mjx")` MJX's with each depth bounded by the radius, this
project's collider until 2026-12-16); MuJoCo's C collider (used by render.py) is not touched.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco.mjx._src import collision_convex, collision_driver, math
from mujoco.mjx._src.types import GeomType

_KEY = (GeomType.HFIELD, GeomType.SPHERE)
_CAPSULE_KEY = (GeomType.HFIELD, GeomType.CAPSULE)
_MANIFOLD_TOLERANCE = 1e-3  # m: contacts this much shallower than the deepest are dropped (MJX's)
# A capsule is collided as this many spheres of its radius spread evenly along its segment.
# Spheres `spacing` apart leave the capsule's surface short by r - sqrt(r^2 - (spacing / 2)^2)
# midway between them; `check_capsule` holds the spacing to 1.5 r (at most 0.34 r, 6 mm for the
# shanks' 1.75 cm).
CAPSULE_SAMPLES = 12
CAPSULE_MAX_RADIUS = 0.02  # m: the sampled spheres' sub-grid is sized for this radius


def closest_point_on_triangle(p: jax.Array, a: jax.Array, b: jax.Array, c: jax.Array) -> jax.Array:
    """Closest point to p [3] on each triangle (a, b, c) [T, 3] -> [T, 3], by the triangle's
    Voronoi regions (vertices, edges, face)."""
    ab, ac, ap = b - a, c - a, p - a
    dot = lambda u, v: jnp.sum(u * v, axis=-1)
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp, cp = p - b, p - c
    d3, d4 = dot(ab, bp), dot(ac, bp)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    safe = lambda x: jnp.where(jnp.abs(x) > 1e-12, x, 1e-12)
    total = safe(va + vb + vc)
    face = a + ab * (vb / total)[:, None] + ac * (vc / total)[:, None]
    edge_bc = b + (c - b) * ((d4 - d3) / safe((d4 - d3) + (d5 - d6)))[:, None]
    edge_ac = a + ac * (d2 / safe(d2 - d6))[:, None]
    edge_ab = a + ab * (d1 / safe(d1 - d3))[:, None]
    # The regions in order of precedence: the first that holds gives the point.
    regions = [
        ((d1 <= 0) & (d2 <= 0), a),
        ((d3 >= 0) & (d4 <= d3), b),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), edge_ab),
        ((d6 >= 0) & (d5 <= d6), c),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), edge_ac),
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), edge_bc),
    ]
    point = face
    for holds, candidate in reversed(regions):
        point = jnp.where(holds[:, None], candidate, point)
    return point


def _surface_height(h, x: jax.Array, y: jax.Array) -> jax.Array:
    """Height of the heightfield's surface (heightfield frame) at (x, y): MuJoCo's triangles, as
    `terrains.scan.height_at` takes them, read from MJX's [ncol, nrow] data by four gathers (a
    scaled or transposed copy of the 5000 x 4000 field would cost more than the collision)."""
    dx, dy = 2 * h.size[0] / (h.ncol - 1), 2 * h.size[1] / (h.nrow - 1)
    u = jnp.clip((x + h.size[0]) / dx, 0.0, h.ncol - 1.0)
    v = jnp.clip((y + h.size[1]) / dy, 0.0, h.nrow - 1.0)
    col = jnp.clip(jnp.floor(u), 0, h.ncol - 2).astype(int)
    row = jnp.clip(jnp.floor(v), 0, h.nrow - 2).astype(int)
    u, v = u - col, v - row
    z = lambda c, r: h.data[col + c, row + r]
    lower = (1 - u) * z(0, 0) + (u - v) * z(1, 0) + v * z(1, 1)  # (0,0), (1,0), (1,1)
    upper = (1 - v) * z(0, 0) + u * z(1, 1) + (v - u) * z(0, 1)  # (0,0), (1,1), (0,1)
    return jnp.where(u >= v, lower, upper) * h.size[2]


def _triangles(h, centre: jax.Array, radius: jax.Array, subgrid_size) -> jax.Array:
    """The surface triangles [2 * cells, 3 vertices, 3] of the sub-grid of cells under the sphere."""
    dx, dy = 2 * h.size[0] / (h.ncol - 1), 2 * h.size[1] / (h.nrow - 1)
    col0 = jnp.floor((centre[0] - radius + h.size[0]) / dx).astype(int)
    row0 = jnp.floor((centre[1] - radius + h.size[1]) / dy).astype(int)
    rows = jnp.repeat(jnp.arange(subgrid_size[1]), subgrid_size[0])
    cols = jnp.tile(jnp.arange(subgrid_size[0]), subgrid_size[1])
    col = jnp.clip(col0 + cols, 0, h.ncol - 2)
    row = jnp.clip(row0 + rows, 0, h.nrow - 2)

    def vertex(c, r):
        return jnp.stack([dx * (col + c) - h.size[0], dy * (row + r) - h.size[1],
                          h.data[col + c, row + r] * h.size[2]], axis=-1)

    return cell_triangles(vertex)


def cell_triangles(vertex) -> jax.Array:
    """MuJoCo's split of heightfield cells into two triangles, (0,0)-(1,1)-(0,1) and
    (0,0)-(1,0)-(1,1): `vertex(dc, dr)` gives the cells' corner (col + dc, row + dr) [..., cells, 3]
    -> triangles [..., 2 * cells, 3 vertices, 3]."""
    v00, v10, v01, v11 = vertex(0, 0), vertex(1, 0), vertex(0, 1), vertex(1, 1)
    return jnp.concatenate([jnp.stack([v00, v11, v01], axis=-2),
                            jnp.stack([v00, v10, v11], axis=-2)], axis=-3)


def _unique_points(idx: jax.Array, pos: jax.Array) -> jax.Array:
    """[4] bool: the chosen contacts that neither repeat an earlier one nor sit at its point (two
    triangles that share an edge give the same closest point on it)."""
    same = (idx[:, None] == idx[None, :]) | (
        jnp.sum((pos[:, None] - pos[None, :]) ** 2, axis=-1) < 1e-12)
    earlier = jnp.tril(jnp.ones((idx.shape[0],) * 2, bool), k=-1)
    return ~jnp.any(same & earlier, axis=1)


def _sphere_heightfield(h, s, subgrid_size, ncon):
    """Collider of MJX's signature for one (heightfield, sphere) pair: dist [ncon] (1 where no
    contact), pos [ncon, 3], frame [ncon, 3, 3] (row 0: the normal, from the terrain to the sphere).
    With ncon 4 the contacts are MJX's manifold of the touching points; with 2 its first two
    (a touching point and the one farthest from it); with 1 the deepest point."""
    centre = h.mat.T @ (s.pos - h.pos)
    radius = s.size[0]
    triangles = _triangles(h, centre, radius, subgrid_size)
    closest = closest_point_on_triangle(centre, triangles[:, 0], triangles[:, 1], triangles[:, 2])
    offset = centre - closest
    distance = jnp.linalg.norm(offset, axis=-1)
    face_normal = jnp.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    face_normal /= jnp.linalg.norm(face_normal, axis=-1, keepdims=True)  # upward by the winding
    buried = centre[2] < _surface_height(h, centre[0], centre[1])
    # From a buried centre the way out is from the centre to the surface, the reverse of `offset`.
    direction = offset / jnp.maximum(distance, 1e-9)[:, None] * jnp.where(buried, -1.0, 1.0)
    normal = jnp.where((distance > 1e-9)[:, None], direction, face_normal)
    nearest = jnp.arange(distance.shape[0]) == jnp.argmin(distance)
    dist = jnp.where(buried, jnp.where(nearest, -radius, 1.0), distance - radius)
    pos = closest + normal * (dist / 2)[:, None]  # midway between the surface and the sphere

    if ncon == 1:
        idx = jnp.argmin(dist)[None]
    else:
        touching = dist < jnp.minimum(0.0, dist.min() + _MANIFOLD_TOLERANCE)
        idx = collision_convex._manifold_points(pos, touching, jnp.mean(normal, axis=0))[:ncon]
    dist, pos, normal = dist[idx], pos[idx], normal[idx]
    dist = jnp.where(_unique_points(idx, pos), dist, 1.0)
    pos = jax.vmap(lambda p: h.mat @ p + h.pos)(pos)
    normal = jax.vmap(lambda n: h.mat @ n)(normal)
    frame = jax.vmap(math.make_frame)(normal)
    if ncon == 1:  # MJX's collider wrapper takes a single contact unbatched
        return dist[0], pos[0], frame[0]
    return dist, pos, frame


def _capsule_heightfield(h, s, subgrid_size):
    """Collider of MJX's signature for one (heightfield, capsule) pair, one contact: the deepest of
    `CAPSULE_SAMPLES` spheres of the capsule's radius centred along its segment (local z), each
    collided with the surface triangles of its own sub-grid as `_sphere_heightfield` does.

    MJX's `subgrid_size` is sized for the capsule's bounding sphere (17 x 17 cells for a 28 cm
    shank at 2 cm); the spheres' sub-grids (12 of 3 x 3 at 2 cm) hold about a third of those
    cells."""
    del subgrid_size
    dx, dy = 2 * h.size[0] / (h.ncol - 1), 2 * h.size[1] / (h.nrow - 1)
    sample_grid = (min(int(np.ceil(2 * CAPSULE_MAX_RADIUS / dx)) + 1, h.ncol),
                   min(int(np.ceil(2 * CAPSULE_MAX_RADIUS / dy)) + 1, h.nrow))
    offsets = jnp.linspace(-1.0, 1.0, CAPSULE_SAMPLES) * s.size[1]
    dist, pos, frame = jax.vmap(lambda t: _sphere_heightfield(
        h, s.replace(pos=s.pos + s.mat[:, 2] * t), sample_grid, 1))(offsets)
    deepest = jnp.argmin(dist)
    return dist[deepest], pos[deepest], frame[deepest]


def check_capsule(name: str, radius: float, half_length: float) -> None:
    """Raises if the capsule collider cannot hold a capsule of this size (see `CAPSULE_SAMPLES`)."""
    spacing = 2 * half_length / (CAPSULE_SAMPLES - 1)
    if radius > CAPSULE_MAX_RADIUS or spacing > 1.5 * radius:
        raise ValueError(f"capsule {name!r} (radius {radius:.4f} m, length {2 * half_length:.3f} m)"
                         f" is beyond the heightfield capsule collider: radius at most "
                         f"{CAPSULE_MAX_RADIUS} m and length at most "
                         f"{1.5 * radius * (CAPSULE_SAMPLES - 1):.3f} m for that radius")


def _depth_bounded(collider):
    """MJX's collider with each depth bounded by the sphere's radius and the contact point moved
    onto the sphere along the same normal (the collider of commits before 2026-12-16; it leaves
    MJX's phantom contacts in place, at the bound)."""
    def collide(m, d, key, geom):
        dist, pos, frame = collider(m, d, key, geom)
        sphere = jnp.repeat(geom[:, 1], collider.ncon)
        radius = m.geom_size[sphere, 0]
        bounded = jnp.maximum(dist, -radius)
        on_sphere = d.geom_xpos[sphere] - frame[:, 0, :] * (radius + bounded / 2)[:, None]
        pos = jnp.where((dist < -radius)[:, None], on_sphere, pos)
        return bounded, pos, frame

    collide.ncon = collider.ncon
    return collide


def _surface_collider(ncon: int):
    collide = lambda h, s, subgrid_size: _sphere_heightfield(h, s, subgrid_size, ncon)
    return collision_convex.collider(ncon=ncon)(collide)


# Contacts per (heightfield, sphere) pair that the surface collider can keep: every slot is a
# constraint row of the solver whether it touches or not (3 rows each on the elliptic cone).
SURFACE_CONTACTS = (1, 2, 4)
_SURFACE = {n: _surface_collider(n) for n in SURFACE_CONTACTS}
sphere_heightfield = _SURFACE[4]

_MJX_OWN = collision_driver._COLLISION_FUNC[_KEY]
_MJX_OWN = getattr(_MJX_OWN, "mjx_own", _MJX_OWN)  # a reimported module finds ours in the table
COLLIDERS = {"surface": sphere_heightfield, "bounded_mjx": _depth_bounded(_MJX_OWN), "mjx": _MJX_OWN}
for _collider in (*COLLIDERS.values(), *_SURFACE.values()):
    _collider.mjx_own = _MJX_OWN
_MJX_OWN_CAPSULE = collision_driver._COLLISION_FUNC[_CAPSULE_KEY]
_MJX_OWN_CAPSULE = getattr(_MJX_OWN_CAPSULE, "mjx_own", _MJX_OWN_CAPSULE)
capsule_heightfield = collision_convex.collider(ncon=1)(_capsule_heightfield)
capsule_heightfield.mjx_own = _MJX_OWN_CAPSULE


def use(name: str, contacts: int = 4) -> None:
    """Puts collider `name` of `COLLIDERS` in MJX's table for (heightfield, sphere) pairs, and for
    (heightfield, capsule) pairs the surface capsule collider ("surface") or MJX's own: it holds
    for every function traced after, in every MJX model of the process. The surface collider keeps
    up to `contacts` (`SURFACE_CONTACTS`) per sphere and one per capsule; MJX's colliders keep
    their four."""
    if name not in COLLIDERS:
        raise ValueError(f"sphere-heightfield collider must be one of {sorted(COLLIDERS)}, "
                         f"not {name!r}")
    if contacts not in SURFACE_CONTACTS:
        raise ValueError(f"sim.sphere_contacts must be one of {SURFACE_CONTACTS}, not {contacts!r}")
    collider = _SURFACE[contacts] if name == "surface" else COLLIDERS[name]
    collision_driver._COLLISION_FUNC[_KEY] = collider
    collision_driver._COLLISION_FUNC[_CAPSULE_KEY] = (
        capsule_heightfield if name == "surface" else _MJX_OWN_CAPSULE)
