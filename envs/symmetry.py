"""Left-right and front-back mirrors of observations and actions.

An env declares its observation as named blocks (`layout`, a tuple of (name, size)); each block's
name says how it mirrors:

* vectors (base linear velocity, projected gravity, target position in the yaw frame) flip the
  mirrored axis; axial vectors (angular velocity) flip the other two (w' = det(M) M w);
* joint-space blocks (joint positions and velocities, actions) permute legs and flip signs by the
  maps of `envs.anymal_d`;
* the height scan (25 x 16, x-major, centred on the base) flips its y axis (left-right) or x axis
  (front-back);
* the target heading, observed as (cos, sin) of psi* - psi, becomes -(psi* - psi) under both mirrors:
  the heading task is symmetric in the yaw error's sign (its dynamics d(psi)/dt = w_z flip with w_z),
  which makes the front-back mirror a symmetry of the task as well, though a robot turned about
  front-back would face the opposite way;
* a velocity command (v_x, v_y, w_z) mirrors as a vector in x, y and an axial z;
* time left and other scalars are unchanged.

Mirroring twice is the identity; "both" is left-right after front-back.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from envs import anymal_d
from terrains.scan import SCAN_SHAPE

KINDS = ("lr", "fb", "both")

_VECTOR = {"lr": anymal_d.MIRROR_LR_VECTOR, "fb": anymal_d.MIRROR_FB_VECTOR}
_AXIAL = {"lr": anymal_d.MIRROR_LR_AXIAL, "fb": anymal_d.MIRROR_FB_AXIAL}
_JOINT = {"lr": (anymal_d.MIRROR_LR_PERM, anymal_d.MIRROR_LR_SIGN),
          "fb": (anymal_d.MIRROR_FB_PERM, anymal_d.MIRROR_FB_SIGN)}


def mirror_joints(x: jax.Array, kind: str) -> jax.Array:
    """[..., 12] joint-space vector (also an action) mirrored."""
    if kind == "both":
        return mirror_joints(mirror_joints(x, "fb"), "lr")
    perm, sign = _JOINT[kind]
    return x[..., perm] * sign


def _mirror_block(name: str, block: jax.Array, kind: str) -> jax.Array:
    if name in ("base_lin_vel", "gravity"):
        return block * _VECTOR[kind]
    if name == "target_pos":
        return block * _VECTOR[kind][:2]
    if name == "base_ang_vel":
        return block * _AXIAL[kind]
    if name in ("joint_pos", "joint_vel", "last_action"):
        return mirror_joints(block, kind)
    if name == "target_heading":
        return block * np.array([1.0, -1.0], np.float32)
    if name == "command":
        return block * np.concatenate([_VECTOR[kind][:2], _AXIAL[kind][2:]])
    if name == "height_scan":
        grid = block.reshape(block.shape[:-1] + SCAN_SHAPE)
        grid = jnp.flip(grid, axis=-1 if kind == "lr" else -2)
        return grid.reshape(block.shape)
    if name == "time_left":
        return block
    raise ValueError(f"no mirror rule for observation block {name!r}")


def mirror_observation(obs: jax.Array, layout: tuple[tuple[str, int], ...], kind: str) -> jax.Array:
    """[..., sum(sizes)] observation mirrored block by block."""
    if kind == "both":
        return mirror_observation(mirror_observation(obs, layout, "fb"), layout, "lr")
    if kind not in _VECTOR:
        raise ValueError(f"unknown mirror {kind!r}; expected one of {KINDS}")
    blocks, start = [], 0
    for name, size in layout:
        blocks.append(_mirror_block(name, obs[..., start:start + size], kind))
        start += size
    if start != obs.shape[-1]:
        raise ValueError(f"layout covers {start} entries, observation has {obs.shape[-1]}")
    return jnp.concatenate(blocks, axis=-1)
