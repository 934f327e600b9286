"""The velocity-tracking variant of the navigation env, for the paper's "w/o navigation" ablation.

Same robot, terrain, physics, randomization and terminations; the task is Rudin et al.'s velocity
tracking (legged_gym): follow a base-frame command (v_x, v_y) and a yaw rate that turns the robot
toward a commanded heading, by default 0.8 m/s straight ahead (the paper's test command). Reward
terms and weights are legged_gym's; the curriculum (`velocity` mode) promotes a robot that walked
more than half a tile and demotes one that walked less than half its commanded distance. An episode
succeeds when the robot walked the shortest target distance of `task` without falling.

The observation replaces the target position, target heading and time left by the command.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from ml_collections import config_dict

from envs import curriculum, navigation, rewards

LAYOUT = tuple(block for block in navigation.LAYOUT
               if block[0] not in ("target_pos", "target_heading", "time_left")) + (("command", 3),)


class VelocityInputs(NamedTuple):
    """What the velocity-tracking terms read, for one env after one control step."""

    command: jax.Array  # [3] v_x, v_y (base frame), yaw rate
    lin_vel_body: jax.Array  # [3]
    ang_vel: jax.Array  # [3] base frame
    joint_acc: jax.Array  # [12]
    torque: jax.Array
    action: jax.Array
    last_action: jax.Array
    collisions: jax.Array
    terminated: jax.Array
    first_contact: jax.Array  # [4] feet touching down this step
    air_time: jax.Array  # [4] seconds in the air before this step


def tracking_lin_vel(x, c):
    return jnp.exp(-jnp.sum((x.command[:2] - x.lin_vel_body[:2]) ** 2) / c.sigma)


def tracking_ang_vel(x, c):
    return jnp.exp(-(x.command[2] - x.ang_vel[2]) ** 2 / c.sigma)


def lin_vel_z(x, c):
    return x.lin_vel_body[2] ** 2


def ang_vel_xy(x, c):
    return jnp.sum(x.ang_vel[:2] ** 2)


def joint_acceleration(x, c):
    return jnp.sum(x.joint_acc ** 2)


def feet_air_time(x, c):
    moving = jnp.linalg.norm(x.command[:2]) > 0.1
    return jnp.sum((x.air_time - c.target) * x.first_contact) * moving


TERMS = {f.__name__: f for f in (tracking_lin_vel, tracking_ang_vel, lin_vel_z, ang_vel_xy,
                                 joint_acceleration, feet_air_time)}
TERMS.update({name: rewards.TERMS[name] for name in ("torque", "action_rate", "collision",
                                                     "termination")})


def default_config() -> config_dict.ConfigDict:
    config = navigation.default_config()
    config.rewards = config_dict.ConfigDict(dict(
        tracking_lin_vel=dict(weight=1.0, sigma=0.25),
        tracking_ang_vel=dict(weight=0.5, sigma=0.25),
        lin_vel_z=dict(weight=-2.0),
        ang_vel_xy=dict(weight=-0.05),
        torque=dict(weight=-0.00001),
        joint_acceleration=dict(weight=-2.5e-7),
        feet_air_time=dict(weight=1.0, target=0.5),
        collision=dict(weight=-1.0),
        action_rate=dict(weight=-0.01),
        termination=dict(weight=0.0),
    ))
    config.velocity = config_dict.ConfigDict(dict(
        lin_x=(0.8, 0.8), lin_y=(0.0, 0.0), heading_range=0.0, heading_gain=0.5,
        max_yaw_rate=1.0, contact_force=1.0))
    config.curriculum.mode = "velocity"
    return config


class VelocityEnv(navigation.NavigationEnv):
    """Track a velocity command on the same terrains (see the module docstring)."""

    layout = LAYOUT
    reward_terms = TERMS
    curriculum_modes = ("velocity", "fixed")

    def _sample_task(self, rng, xy, travel):
        c = self.config.velocity
        keys = jax.random.split(rng, 3)
        command = jnp.array([jax.random.uniform(keys[0], (), minval=c.lin_x[0], maxval=c.lin_x[1]),
                             jax.random.uniform(keys[1], (), minval=c.lin_y[0], maxval=c.lin_y[1])])
        heading = travel + jax.random.uniform(keys[2], (), minval=-c.heading_range,
                                              maxval=c.heading_range)
        return dict(command=command, heading=heading, start_pos=xy, air_time=jnp.zeros(4),
                    prev_joint_vel=jnp.zeros(12))

    def _command(self, data, info):
        c = self.config.velocity
        error = navigation.wrap_angle(info["heading"] - navigation.yaw_of(data.qpos[3:7]))
        yaw_rate = jnp.clip(c.heading_gain * error, -c.max_yaw_rate, c.max_yaw_rate)
        return jnp.concatenate([info["command"], yaw_rate[None]])

    def _task_observation(self, data, info):
        return {"command": self._command(data, info)}

    def _reward_terms(self, physical, data, info):
        contact = physical["feet_force"] > self.config.velocity.contact_force
        rot = navigation.quat_to_mat(data.qpos[3:7])
        inputs = VelocityInputs(
            command=self._command(data, info), lin_vel_body=rot.T @ physical["lin_vel"],
            ang_vel=physical["ang_vel"],
            joint_acc=(physical["joint_vel"] - info["prev_joint_vel"]) / self.dt,
            torque=physical["torque"], action=physical["action"],
            last_action=physical["last_action"], collisions=physical["collisions"],
            terminated=physical["terminated"],
            first_contact=(contact & (info["air_time"] > 0)).astype(jnp.float32),
            air_time=info["air_time"] + self.dt)
        return rewards.compute(inputs, self.config.rewards, self.dt, terms=TERMS)

    def _advance_task(self, info, physical):
        contact = physical["feet_force"] > self.config.velocity.contact_force
        return dict(info, air_time=jnp.where(contact, 0.0, info["air_time"] + self.dt),
                    prev_joint_vel=physical["joint_vel"])

    def _at_goal(self, data, info):
        """Having walked at least the shortest target distance (`task.target_distance[0]`;
        evaluate.py sets it to the distance tested) from the spawn point."""
        walked = jnp.linalg.norm(data.qpos[:2] - info["start_pos"])
        return walked >= self.config.task.target_distance[0]

    def _outcome(self, data, info, fell, time_out):
        """Success: no fall by the time-out, at the goal (`_at_goal`); progress and distance:
        metres walked from the spawn point."""
        walked = jnp.linalg.norm(data.qpos[:2] - info["start_pos"])
        return time_out & ~fell & self._at_goal(data, info), walked, walked

    def _blowup_outcome(self, info):
        return jnp.zeros(()), jnp.zeros(())

    def _next_band(self, info, success, walked, rng):
        if self.config.curriculum.mode == "fixed":
            return info["band"]
        commanded = jnp.linalg.norm(info["command"]) * info["episode_length"]
        return curriculum.next_band_velocity(info["band"], walked, commanded, self.grid.tile_size,
                                             rng, num_bands=self.num_bands)
