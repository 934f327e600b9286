"""The paper's reward table, one small function per row.

Each term maps `RewardInputs` (one env, unbatched) to a scalar; `compute` scales each by its weight from
config and by the control step `dt`, as legged_gym does, so a term's weight is its rate per second and
the tracking rewards, masked to their last `duration` seconds with the paper's
delta_T(t0) = 1(t > T - t0) / t0, add up to their weight over an episode that ends at the target.

The termination penalty is the exception (`per_second=False`): an event, charged its weight once.
Scaled by dt the paper's -200 would be -200 x 0.02 = -4, less than what 7 s of standing costs under
"Don't wait" alone (-1/s), so falling at once is the best return a policy that cannot yet walk can
get: in the H100 run of 2026-12-14 (results/train_attempt2_h100_learned_to_fall.log) every episode
ended in a fall within 0.23 s after 800 iterations, and with std 0.5 on an H200 every episode ended
in a lunge and a fall after 1.5 s (results/ab1_h200.md). Charged -200 once, the robots stood still
for 382 iterations on an H100 (results/train_attempt3_h100_stands.log). Our default is -50 once, a
measured deviation from the table's -200: of four 96-iteration H200 runs it survived (7 % falls)
with the steepest fall of the remaining distance and the best return (results/ab1_h200.md).

Masks (appendix table): delta_T(t0) duration mask, delta_p(d0) = 1(|p - p*| < d0) position mask,
delta_psi(theta0) = 1(|psi - psi*| < theta0) heading mask.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from ml_collections import config_dict

from envs import anymal_d


class RewardInputs(NamedTuple):
    """What the reward terms read, for one env after one control step.

    Attributes:
      time: seconds since the episode started (after this step).
      episode_length: T, seconds.
      distance: |p - p*|, metres (2-D base position to target).
      heading_error: psi - psi*, wrapped to [-pi, pi].
      to_target: [2] unit vector from the base to the target (world xy).
      lin_vel: [3] base linear velocity, world frame.
      ang_vel: [3] base angular velocity, base frame.
      base_lin_acc, base_ang_acc: [3] finite-difference accelerations of the two above.
      feet_acc: [4, 3] finite-difference foot accelerations, world frame.
      joint_vel: [12].
      action, last_action: [12] policy outputs of this and the previous step.
      torque: [12] applied joint torques (after the drives' torque-speed limit).
      feet_force: [4] contact force magnitudes, N.
      collisions: number of thigh and shank segments touching the terrain.
      terminated: 1.0 if the episode ended early (a fall), else 0.0.
      base_height: base height above the terrain under it, metres.
      gravity: [3] gravity direction in the base frame.
      iteration: the training iteration (for the exploration terms of the first iterations).
    """

    time: jax.Array
    episode_length: jax.Array
    distance: jax.Array
    heading_error: jax.Array
    to_target: jax.Array
    lin_vel: jax.Array
    ang_vel: jax.Array
    base_lin_acc: jax.Array
    base_ang_acc: jax.Array
    feet_acc: jax.Array
    joint_vel: jax.Array
    action: jax.Array
    last_action: jax.Array
    torque: jax.Array
    feet_force: jax.Array
    collisions: jax.Array
    terminated: jax.Array
    base_height: jax.Array
    gravity: jax.Array
    iteration: jax.Array


def duration_mask(x: RewardInputs, duration: float) -> jax.Array:
    """delta_T(t0): 1 / t0 during the last t0 seconds of the episode, else 0."""
    return (x.time > x.episode_length - duration) / duration


def position_mask(x: RewardInputs, radius: float) -> jax.Array:
    """delta_p(d0): 1 within d0 metres of the target."""
    return (x.distance < radius).astype(jnp.float32)


def heading_mask(x: RewardInputs, angle: float) -> jax.Array:
    """delta_psi(theta0): 1 within theta0 radians of the target heading."""
    return (jnp.abs(x.heading_error) < angle).astype(jnp.float32)


def _at_target(x: RewardInputs, c: config_dict.ConfigDict) -> jax.Array:
    return position_mask(x, c.radius) * heading_mask(x, c.angle) * duration_mask(x, c.duration)


def position_tracking(x, c):
    """The table's 1 / (1 + d^2) with d in units of `c.scale` (1 m: the paper's)."""
    return duration_mask(x, c.duration) / (1.0 + (x.distance / c.scale) ** 2)


def heading_tracking(x, c):
    return position_mask(x, c.radius) * duration_mask(x, c.duration) / (1.0 + x.heading_error ** 2)


def termination(x, c):
    return x.terminated


def collision(x, c):
    return x.collisions


def joint_velocity(x, c):
    return jnp.sum(x.joint_vel ** 2)


def joint_velocity_limit(x, c):
    """Excess over `fraction` of the limit, at most `max_excess` rad/s per joint (legged_gym's clip:
    unclipped, the action noise of the first iterations cost ~20 per episode on the CPU stones run,
    more than reaching the target earns)."""
    excess = jnp.abs(x.joint_vel) - c.fraction * anymal_d.VELOCITY_LIMIT
    return jnp.sum(jnp.clip(excess, 0.0, c.max_excess))


def base_acceleration(x, c):
    return jnp.sum(x.base_lin_acc ** 2) + c.angular_factor * jnp.sum(x.base_ang_acc ** 2)


def feet_acceleration(x, c):
    return jnp.sum(jnp.linalg.norm(x.feet_acc, axis=-1))


def action_rate(x, c):
    return jnp.sum((x.action - x.last_action) ** 2)


def torque(x, c):
    return jnp.sum(x.torque ** 2)


def torque_limit(x, c):
    """Applied torque over `fraction` of the drives' peak, as legged_gym computes it: 0 at
    fraction 1 (the drives never exceed their peak), active for Balance-Beams' 0.8. (On the PD
    law's unclipped torques it charged the exploration noise ~20 per episode on the CPU stones run.)"""
    return jnp.sum(jnp.maximum(jnp.abs(x.torque) - c.fraction * anymal_d.EFFORT_LIMIT, 0.0))


def contact_force(x, c):
    return jnp.sum(jnp.clip(x.feet_force - c.threshold, 0.0, c.threshold) ** 2)


def dont_wait(x, c):
    """Penalised (weight < 0) while slower than `speed` and farther than `radius` from the target.

    On the 3-D base velocity (`planar=False`, the table read literally) a robot bobbing in place
    escapes it: at checkpoint 814 the base moved slower than 0.2 m/s in the plane 74-83 % of the
    time but in 3-D only 12 % (scripts/gait_check.py, sampled and deterministic policy). On the
    planar velocity (the default) the same checkpoint closed in faster on its targets over the next
    90 iterations (remaining-distance ratio 0.667 vs 0.706, results/ab_dont_wait_h200.md).
    """
    velocity = x.lin_vel[:2] if c.planar else x.lin_vel
    slow = (jnp.linalg.norm(velocity) < c.speed).astype(jnp.float32)
    return (1.0 - position_mask(x, c.radius)) * slow


def move_in_direction(x, c):
    """cos of the angle between the base velocity and the direction to the target, for the first
    `iterations`, farther than `radius` from the target (0: everywhere, the paper's).

    The cosine does not depend on speed. So near the target a robot that creeps toward it and steps
    away fast earns more than one that stands, which matters only when the term stays on (as
    configs/se.py keeps it): the generalist 2292, trained so, ends only 20 % of its flat-ground
    episodes at the target where 66 % got there (results/gen_bb_h200.md). `radius` > 0 turns the
    term off that close to the target. Measured at the success radius (0.5 m), resumed from 2292
    beside a control: fewer robots got there and fewer stayed (flat ground, 2 m: 43 % within, 10 %
    at the end, against the control's 76 % and 35 %; results/gate_h200.md), so it stays 0.
    """
    planar = x.lin_vel[:2]
    cosine = jnp.dot(planar, x.to_target) / (jnp.linalg.norm(planar) + 1e-6)
    return cosine * (x.iteration < c.iterations) * (1.0 - position_mask(x, c.radius))


def stand_still(x, c):
    return _at_target(x, c) * (c.linear_factor * jnp.linalg.norm(x.lin_vel)
                               + c.angular_factor * jnp.linalg.norm(x.ang_vel))


def aggressive_motion(x, c):
    speed = jnp.linalg.norm(x.lin_vel[:2])
    return jnp.where(speed > c.speed, (speed - c.speed) ** 2, 0.0)


def stand_pose(x, c):
    return _at_target(x, c) * (jnp.abs(x.base_height - c.height) + x.gravity[0] ** 2
                               + x.gravity[1] ** 2)


TERMS = {f.__name__: f for f in (
    position_tracking, heading_tracking, termination, collision, joint_velocity,
    joint_velocity_limit, base_acceleration, feet_acceleration, action_rate, torque, torque_limit,
    contact_force, dont_wait, move_in_direction, stand_still, aggressive_motion, stand_pose)}


def default_config() -> config_dict.ConfigDict:
    """The appendix table's weights and mask parameters for Stones-Everywhere (and Stepping-Beams).

    The "S2" and "BB" overrides of the table live in `configs/s2.py` and `configs/bb.py`.
    """
    return config_dict.ConfigDict(dict(
        position_tracking=dict(weight=10.0, duration=2.0, scale=1.0),
        heading_tracking=dict(weight=5.0, radius=2.0, duration=4.0),
        termination=dict(weight=-50.0, per_second=False),  # table: -200 (see above)
        collision=dict(weight=-1.0),
        joint_velocity=dict(weight=-0.001),
        joint_velocity_limit=dict(weight=-1.0, fraction=0.9, max_excess=1.0),
        base_acceleration=dict(weight=-0.001, angular_factor=0.02),
        feet_acceleration=dict(weight=-0.0005),
        action_rate=dict(weight=-0.01),
        torque=dict(weight=-0.00001),
        torque_limit=dict(weight=-0.2, fraction=1.0),
        contact_force=dict(weight=-0.000025, threshold=700.0),
        dont_wait=dict(weight=-1.0, radius=1.0, speed=0.2, planar=True),  # see dont_wait()
        move_in_direction=dict(weight=1.0, iterations=150, radius=0.0),  # see move_in_direction()
        stand_still=dict(weight=-1.0, radius=0.25, angle=0.5, duration=1.0, linear_factor=2.5,
                         angular_factor=1.0),
        aggressive_motion=dict(weight=0.0, speed=1.0),
        stand_pose=dict(weight=0.0, radius=0.25, angle=0.5, duration=1.0, height=0.6),
    ))


def compute(x: RewardInputs, config: config_dict.ConfigDict, dt: float,
            terms=TERMS) -> dict[str, jax.Array]:
    """Each configured term times its weight and `dt` (once per event for a term with
    `per_second=False`): {name: scalar}. Unknown names raise."""
    unknown = set(config.keys()) - set(terms)
    if unknown:
        raise ValueError(f"unknown reward terms in config: {sorted(unknown)}; known: {sorted(terms)}")
    return {name: config[name].weight * (dt if config[name].get("per_second", True) else 1.0)
            * terms[name](x, config[name])
            for name in config.keys() if config[name].weight != 0.0}
