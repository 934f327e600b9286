"""A bound on the depth of MJX's sphere-heightfield contacts, the cause of the simulation blow-ups.

MJX collides a sphere with a heightfield cell by cell, each cell two triangular prisms, and takes the
prism face with the best separating axis. Next to a stone the cell between the stone top and the
pit floor is a prism one cell (2 cm) wide and up to a metre tall. When a foot in the pit touches that
wall, the projection of its centre on the chosen face can fall outside the face, and the contact is
then measured to the face's nearest edge point, up to a metre away: MJX reports depths of 0.8-1.5 m
for a 3 cm foot that is 1-2 cm inside the wall (`tests/test_anymal_d.py` rebuilds one such case), and
the solver answers with speeds above 100 m/s. Under random actions on Stones-Everywhere levels 0-1,
35 of 76,800 env-steps blew up this way; with the bound, none (`results/blowups_cpu.md`).

`install()` wraps MJX's sphere-heightfield collider: a contact deeper than the sphere's radius is
given the radius as its depth (legitimate foot contacts stay within about 2.5 cm) and a contact point
on the sphere, along the same normal (the wall's, which pushes the foot out of it). Contacts within
the radius are unchanged. The wrapper goes into MJX's collider table, so it holds for every MJX model
in the process; MuJoCo's C collider (used by render.py) is not touched.
"""

from __future__ import annotations

import jax.numpy as jnp
from mujoco.mjx._src import collision_driver
from mujoco.mjx._src.types import GeomType

_KEY = (GeomType.HFIELD, GeomType.SPHERE)


def _bounded(collider):
    def collide(m, d, key, geom):
        """MJX collider signature: geom [pairs, 2] (heightfield, sphere) -> dist [pairs * ncon],
        pos [pairs * ncon, 3], frame [pairs * ncon, 3, 3] (row 0: the normal)."""
        dist, pos, frame = collider(m, d, key, geom)
        sphere = jnp.repeat(geom[:, 1], collider.ncon)
        radius = m.geom_size[sphere, 0]
        bounded = jnp.maximum(dist, -radius)
        on_sphere = d.geom_xpos[sphere] - frame[:, 0, :] * (radius + bounded / 2)[:, None]
        pos = jnp.where((dist < -radius)[:, None], on_sphere, pos)
        return bounded, pos, frame

    collide.ncon = collider.ncon
    collide.unbounded = collider
    return collide


def install() -> None:
    """Puts the bounded collider in MJX's table (once; later calls change nothing)."""
    collider = collision_driver._COLLISION_FUNC[_KEY]
    if not hasattr(collider, "unbounded"):
        collision_driver._COLLISION_FUNC[_KEY] = _bounded(collider)


def uninstall() -> None:
    """Puts MJX's own collider back (to show what the bound changes); functions traced after this
    collide without the bound until `install()`."""
    collider = collision_driver._COLLISION_FUNC[_KEY]
    collision_driver._COLLISION_FUNC[_KEY] = getattr(collider, "unbounded", collider)
