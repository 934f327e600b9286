"""Domain randomization: the physical parameters of one episode, sampled at reset, kept in the env state.

Task randomizations of the paper's table (episode length, target distance) live in the env's task
config; the height-scan drift and the centre-of-mass bias of the table, and the usual physical ones
(friction, added base mass, motor strength, pushes) live here. Each has an `enabled` switch; a
disabled one takes its neutral value. Per-env values change the MJX model inside the vmapped step
(`apply`), so every env simulates its own robot without Python-side state.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from ml_collections import config_dict

from envs import anymal_d


class PhysicsParams(NamedTuple):
    """One episode's physical parameters (one env)."""

    com_bias: jax.Array  # [3] m, added to the base's centre of mass (base frame)
    added_mass: jax.Array  # [] kg, added to the base
    friction: jax.Array  # [] sliding friction of feet, knees and terrain
    motor_strength: jax.Array  # [12] factor on every joint torque
    scan_drift: jax.Array  # [3] m, offset of the height scan (x, y shift the points, z the heights)


def default_config() -> config_dict.ConfigDict:
    return config_dict.ConfigDict(dict(
        com_bias=dict(enabled=False, x=(-0.15, 0.15), y=(-0.05, 0.05), z=(-0.1, 0.2)),
        added_mass=dict(enabled=True, range=(-5.0, 5.0)),
        friction=dict(enabled=True, range=(0.5, 1.25)),
        motor_strength=dict(enabled=True, range=(0.9, 1.1)),
        scan_drift=dict(enabled=False, range=0.05),
        push=dict(enabled=True, interval=8.0, max_velocity=0.5),
    ))


def _uniform(rng, low_high, shape=()):
    low, high = low_high
    return jax.random.uniform(rng, shape, minval=low, maxval=high)


def sample(rng: jax.Array, config: config_dict.ConfigDict, nominal_friction: float) -> PhysicsParams:
    """Draws one episode's parameters; disabled entries get their neutral values."""
    keys = jax.random.split(rng, 7)
    c = config
    com = jnp.stack([_uniform(keys[0], c.com_bias.x), _uniform(keys[1], c.com_bias.y),
                     _uniform(keys[2], c.com_bias.z)])
    drift = jax.random.uniform(keys[6], (3,), minval=-c.scan_drift.range, maxval=c.scan_drift.range)
    return PhysicsParams(
        com_bias=com if c.com_bias.enabled else jnp.zeros(3),
        added_mass=_uniform(keys[3], c.added_mass.range) if c.added_mass.enabled else jnp.zeros(()),
        friction=(_uniform(keys[4], c.friction.range) if c.friction.enabled
                  else jnp.asarray(nominal_friction)),
        motor_strength=(_uniform(keys[5], c.motor_strength.range, (anymal_d.NUM_JOINTS,))
                        if c.motor_strength.enabled else jnp.ones(anymal_d.NUM_JOINTS)),
        scan_drift=drift if c.scan_drift.enabled else jnp.zeros(3),
    )


def apply(model, params: PhysicsParams, base_body: int, friction_geoms):
    """The MJX model with one env's base mass, centre of mass and contact friction."""
    friction = model.geom_friction.at[friction_geoms, 0].set(params.friction)
    return model.replace(
        body_mass=model.body_mass.at[base_body].add(params.added_mass),
        body_ipos=model.body_ipos.at[base_body].add(params.com_bias),
        geom_friction=friction)


def push_velocity(rng: jax.Array, config: config_dict.ConfigDict, dt: float) -> jax.Array:
    """A random xy velocity change of the base, applied on average once per `interval` seconds."""
    if not config.push.enabled:
        return jnp.zeros(2)
    happens_key, velocity_key = jax.random.split(rng)
    happens = jax.random.uniform(happens_key) < dt / config.push.interval
    velocity = jax.random.uniform(velocity_key, (2,), minval=-config.push.max_velocity,
                                  maxval=config.push.max_velocity)
    return jnp.where(happens, velocity, 0.0)
