"""The MuJoCo model of one scene: the ANYmal D MJCF plus a terrain grid as a heightfield."""

from __future__ import annotations

import mujoco
import numpy as np

from envs import anymal_d, hfield_contacts
from terrains.grid import TerrainGrid
from terrains import tiles

TERRAIN_GEOM = "terrain"
HFIELD_BASE = 0.3  # m of solid below the heightfield's lowest point (no tunnelling through pit floors)


def build_model(grid: TerrainGrid, *, timestep: float = 0.005, iterations: int = 4,
                ls_iterations: int = 8, impratio: float = 10.0, cone: str = "elliptic",
                friction: float = 1.0, knee_collision: bool = True, shank_collision: bool = False,
                sphere_heightfield: str = "surface", sphere_contacts: int = 2) -> mujoco.MjModel:
    """Compiles the robot on `grid`.

    Args:
      grid: the terrain; its heights become the heightfield `terrain`, centred on the world origin.
        A `flat` grid becomes a plane at height 0 instead: exact, mirror-symmetric (a heightfield's
        triangles are not) and cheaper to collide.
      timestep: physics step in seconds.
      iterations, ls_iterations: constraint solver and line-search iterations.
      impratio: friction-to-normal impedance ratio; at 1 the feet creep apart under a standing robot
        (about 6 cm in 6 s at kp 80), at 10 they hold (about 1 cm).
      cone: friction cone, "elliptic" or "pyramidal". The default stance pushes the feet outward
        with about 0.5 x their normal force; on the pyramidal cone, below a friction of ~0.7 (the
        randomization goes down to 0.5) 4 Newton iterations then leave the contacts unconverged:
        the feet chatter and report up to 36 kN under a robot standing still (the force sum
        averaging 4-6 x its weight at 0.5-0.4). On the elliptic cone 4 iterations keep it at
        1.1-1.2 x down to 0.4 (`results/friction_cone_cpu.md`).
      friction: sliding friction of the terrain (MuJoCo takes the larger of the two geoms').
      knee_collision: let the knee spheres collide with the terrain (the feet always do), as the
        paper's shanks do; the knees' probe sites count for the collision penalty either way. On
        by default since an H200 A/B from checkpoint 1665 trained as well with them (falls 0.7 %
        against 0.9 %) at 0.72 x the bare physics rate (`results/ab_knees_surface_h200.md`);
        checkpoints up to 1665 were trained without them.
      shank_collision: let the shank capsules (the URDF's shank cylinder, radius 1.75 cm, on its
        axis from 3 cm below the knee drive to the foot sphere) collide with the terrain, as that
        cylinder does in Isaac Gym: without them a foot that drops into a gap takes its shank
        through the stone's edge until the knee sphere lands on the stone, 25-30 cm down. With
        the "surface" collider they collide with the surface too, else by MJX's capsule test.
        Off by default: checkpoint 3031 falls about as often with them walking blind into gaps,
        at 0.84x the bare physics rate on the CPU (`results/shank_collision_cpu.md`).
      sphere_heightfield: "surface" (`envs/hfield_contacts.py`: feet and knees against the
        heightfield's surface triangles), "bounded_mjx" (MJX's prism test with each depth bounded
        by the radius, the collider of the checkpoints trained before 2026-12-16) or "mjx" (MJX's
        own, which finds knee spheres 30 cm above a stone's edge a metre deep in it). MJX holds one
        collider table per process, read when a step is traced: the last model built sets it, and
        `NavigationEnv.use_collider` puts an env's own back before each of its traces.
      sphere_contacts: contacts the surface collider keeps per (terrain, sphere) pair, 4, 2 or 1
        (`hfield_contacts.SURFACE_CONTACTS`; MJX's colliders keep their 4); each is three
        solver rows on the elliptic cone whether it touches or not.
    """
    # Before any step traces: the table is read then.
    hfield_contacts.use(sphere_heightfield, sphere_contacts)
    spec = mujoco.MjSpec.from_file(str(anymal_d.XML_PATH))
    spec.option.timestep = timestep
    spec.option.iterations = iterations
    spec.option.ls_iterations = ls_iterations
    spec.option.impratio = impratio
    cones = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
    if cone not in cones:
        raise ValueError(f"sim.cone must be one of {sorted(cones)}, got {cone!r}")
    spec.option.cone = cones[cone]
    contact = dict(name=TERRAIN_GEOM, contype=0, conaffinity=1, condim=3,
                   friction=[friction, 0.005, 0.0001], rgba=[0.55, 0.55, 0.5, 1.0])
    if grid.terrain == "flat":
        half = grid.tile_size / 2
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[half, half, 0.1], **contact)
        return _finish(spec.compile(), knee_collision, shank_collision)
    heights = np.asarray(grid.heights, dtype=np.float64)
    nrow, ncol = heights.shape
    lowest = min(float(heights.min()), -tiles.PIT_DEPTH)
    span = max(float(heights.max()) - lowest, 1e-3)
    data = ((heights - lowest) / span).ravel()
    # MuJoCo rescales `userdata` to [0, 1] when compiling; the exact data is written after compiling.
    spec.add_hfield(name=TERRAIN_GEOM, nrow=nrow, ncol=ncol, userdata=data.astype(np.float32),
                    size=[(ncol - 1) * grid.resolution / 2, (nrow - 1) * grid.resolution / 2,
                          span, HFIELD_BASE])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=TERRAIN_GEOM,
                            pos=[0.0, 0.0, lowest], **contact)
    model = spec.compile()
    model.hfield_data[:] = data
    return _finish(model, knee_collision, shank_collision)


def _finish(model: mujoco.MjModel, knee_collision: bool, shank_collision: bool) -> mujoco.MjModel:
    off = (() if knee_collision else anymal_d.KNEE_GEOMS) + (
        () if shank_collision else anymal_d.SHANK_GEOMS)
    for name in off:
        model.geom(name).contype = 0
    if shank_collision:
        for name in anymal_d.SHANK_GEOMS:
            radius, half_length = model.geom(name).size[:2]
            hfield_contacts.check_capsule(name, float(radius), float(half_length))
    return model
