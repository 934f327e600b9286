"""Each reward term of the paper's table against a hand-computed value."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from envs import anymal_d, rewards

DT = 0.02


def _inputs(**overrides):
    base = dict(
        time=jnp.array(5.5), episode_length=jnp.array(6.0), distance=jnp.array(0.5),
        heading_error=jnp.array(0.3), to_target=jnp.array([1.0, 0.0]),
        lin_vel=jnp.array([0.6, 0.8, 0.0]), ang_vel=jnp.array([0.1, -0.2, 0.3]),
        base_lin_acc=jnp.array([1.0, 2.0, 2.0]), base_ang_acc=jnp.array([10.0, 0.0, 0.0]),
        feet_acc=jnp.array([[3.0, 4.0, 0.0]] * 4), joint_vel=jnp.full(12, 7.0),
        action=jnp.full(12, 0.5), last_action=jnp.full(12, 0.2), torque=jnp.full(12, 10.0),
        feet_force=jnp.array([800.0, 1500.0, 100.0, 700.0]), collisions=jnp.array(2.0),
        terminated=jnp.array(1.0), base_height=jnp.array(0.5), gravity=jnp.array([0.1, 0.2, -0.97]),
        iteration=jnp.array(10))
    base.update(overrides)
    return rewards.RewardInputs(**base)


def _value(name, x, config=None):
    config = config or rewards.default_config()
    return float(rewards.compute(x, config, DT)[name])


def test_masks():
    x = _inputs()
    assert float(rewards.duration_mask(x, 2.0)) == pytest.approx(0.5)  # inside the last 2 s
    assert float(rewards.duration_mask(x, 0.4)) == 0.0
    assert float(rewards.position_mask(x, 1.0)) == 1.0 and float(rewards.position_mask(x, 0.4)) == 0
    assert float(rewards.heading_mask(x, 0.5)) == 1.0 and float(rewards.heading_mask(x, 0.2)) == 0


def test_tracking_terms():
    x = _inputs()
    assert _value("position_tracking", x) == pytest.approx(10 * DT * 0.5 / (1 + 0.25))
    sharp = rewards.default_config()
    sharp.position_tracking.scale = 0.25  # 0.5 m short is 2 units short: a fifth of the reward
    assert _value("position_tracking", x, sharp) == pytest.approx(10 * DT * 0.5 / (1 + 4))
    assert _value("heading_tracking", x) == pytest.approx(5 * DT * (1 / 4) / (1 + 0.09))
    far = _inputs(distance=jnp.array(2.5))
    assert _value("heading_tracking", far) == 0.0  # outside delta_p(2)
    early = _inputs(time=jnp.array(1.0))
    assert _value("position_tracking", early) == 0.0 and _value("heading_tracking", early) == 0.0


def test_penalties():
    x = _inputs()
    expected = {
        "collision": -1 * 2.0,
        "joint_velocity": -0.001 * 12 * 49.0,
        "joint_velocity_limit": -1 * 12 * (7.0 - 0.9 * anymal_d.VELOCITY_LIMIT),
        "base_acceleration": -0.001 * (1 + 4 + 4 + 0.02 * 100),
        "feet_acceleration": -0.0005 * 4 * 5.0,
        "action_rate": -0.01 * 12 * 0.09,
        "torque": -0.00001 * 12 * 100.0,
        "contact_force": -0.000025 * (100.0 ** 2 + 700.0 ** 2),
    }
    for name, value in expected.items():
        assert _value(name, x) == pytest.approx(DT * value, rel=1e-5), name
    # The drives never exceed their peak torque: 0 at the default fraction 1.
    assert "torque_limit" in rewards.compute(x, rewards.default_config(), DT)
    assert _value("torque_limit", _inputs(torque=jnp.full(12, 80.0))) == 0.0
    # An event, not a rate: the whole weight once, whatever the control step.
    weight = rewards.default_config().termination.weight
    assert _value("termination", x) == pytest.approx(weight) and weight != pytest.approx(weight * DT)


def test_limit_terms_clip_as_legged_gym_does():
    # Joint velocity: at most 1 rad/s of excess per joint.
    fast = _inputs(joint_vel=jnp.array([9.0, -20.0, 7.0] + [0.0] * 9))
    excess = 1.0 + 1.0 + (7.0 - 0.9 * anymal_d.VELOCITY_LIMIT)
    assert _value("joint_velocity_limit", fast) == pytest.approx(-DT * excess, rel=1e-5)
    # Torque: the applied torque over 0.8 x 80 N m, Balance-Beams' setting (configs/bb.py).
    config = rewards.default_config()
    config.torque_limit.update(weight=-0.5, fraction=0.8)
    strong = _inputs(torque=jnp.array([70.0, -75.0] + [10.0] * 10))
    assert _value("torque_limit", strong, config) == pytest.approx(-0.5 * DT * (6.0 + 11.0), rel=1e-5)


def test_exploration_and_target_terms():
    slow_far = _inputs(lin_vel=jnp.array([0.1, 0.0, 0.0]), distance=jnp.array(3.0))
    assert _value("dont_wait", slow_far) == pytest.approx(-1 * DT)
    assert _value("dont_wait", _inputs(lin_vel=jnp.array([0.1, 0.0, 0.0]))) == 0.0  # within 1 m
    assert _value("dont_wait", _inputs(distance=jnp.array(3.0))) == 0.0  # moving at 1 m/s
    # Bobbing in place at 0.3 m/s escapes it on the 3-D velocity, not on the planar one (default).
    bobbing = _inputs(lin_vel=jnp.array([0.1, 0.0, 0.3]), distance=jnp.array(3.0))
    literal = rewards.default_config()
    literal.dont_wait.planar = False
    assert _value("dont_wait", bobbing) == pytest.approx(-1 * DT)
    assert _value("dont_wait", bobbing, literal) == 0.0
    # cos of the angle between (0.6, 0.8) and (1, 0) is 0.6; off after 150 iterations.
    assert _value("move_in_direction", _inputs()) == pytest.approx(DT * 0.6, rel=1e-5)
    assert _value("move_in_direction", _inputs(iteration=jnp.array(150))) == 0.0
    gated = rewards.default_config()
    gated.move_in_direction.radius = 0.6  # the robot is 0.5 m away: inside, no pay
    assert _value("move_in_direction", _inputs(), gated) == 0.0
    gated.move_in_direction.radius = 0.4
    assert _value("move_in_direction", _inputs(), gated) == pytest.approx(DT * 0.6, rel=1e-5)
    at_target = _inputs(distance=jnp.array(0.1), heading_error=jnp.array(0.2))
    speed, turn = 1.0, float(np.linalg.norm([0.1, -0.2, 0.3]))
    assert _value("stand_still", at_target) == pytest.approx(-DT * (2.5 * speed + turn), rel=1e-5)
    assert _value("stand_still", _inputs()) == 0.0  # 0.5 m away: outside delta_p(0.25)


def test_terrain_specific_terms_follow_their_overrides():
    config = rewards.default_config()
    assert "aggressive_motion" not in rewards.compute(_inputs(), config, DT)  # weight 0 by default
    config.aggressive_motion.weight = -5.0
    config.stand_pose.weight = -5.0
    fast = _inputs(lin_vel=jnp.array([1.2, 1.6, 0.0]))  # |v_H| = 2
    assert _value("aggressive_motion", fast, config) == pytest.approx(-5 * DT * 1.0)
    assert _value("aggressive_motion", _inputs(), config) == 0.0  # |v_H| = 1
    at_target = _inputs(distance=jnp.array(0.1), heading_error=jnp.array(0.2))
    pose = abs(0.5 - 0.6) + 0.01 + 0.04
    assert _value("stand_pose", at_target, config) == pytest.approx(-5 * DT * pose, rel=1e-5)


def test_unknown_terms_are_rejected():
    config = rewards.default_config()
    config.positon_tracking = dict(weight=1.0)
    with pytest.raises(ValueError, match="positon_tracking"):
        rewards.compute(_inputs(), config, DT)
