"""Mirror maps: involutions, and a symmetry of the physics, not only of the bookkeeping."""

from __future__ import annotations

import copy

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from envs import anymal_d, navigation, symmetry
from tests.conftest import jit_committed


@pytest.mark.parametrize("kind", symmetry.KINDS)
def test_mirroring_twice_is_the_identity(kind):
    rng = np.random.default_rng(0)
    obs = jnp.asarray(rng.normal(size=(3, 450)), jnp.float32)
    action = jnp.asarray(rng.normal(size=(3, 12)), jnp.float32)
    layout = navigation.LAYOUT
    twice = symmetry.mirror_observation(symmetry.mirror_observation(obs, layout, kind), layout, kind)
    np.testing.assert_allclose(twice, obs, atol=1e-6)
    np.testing.assert_allclose(symmetry.mirror_joints(symmetry.mirror_joints(action, kind), kind),
                               action, atol=1e-6)
    assert not np.allclose(symmetry.mirror_observation(obs, layout, kind), obs)


def test_height_scan_mirror_flips_the_right_axis():
    scan = jnp.arange(400.0).reshape(25, 16)  # [x, y]
    obs = jnp.zeros(450).at[-400:].set(scan.ravel())
    lr = symmetry.mirror_observation(obs, navigation.LAYOUT, "lr")[-400:].reshape(25, 16)
    fb = symmetry.mirror_observation(obs, navigation.LAYOUT, "fb")[-400:].reshape(25, 16)
    np.testing.assert_array_equal(lr, scan[:, ::-1])
    np.testing.assert_array_equal(fb, scan[::-1, :])


def _mirror_world(state, kind):
    """The state reflected through the base's vertical plane (base at the origin, yaw 0)."""
    vector = {"lr": anymal_d.MIRROR_LR_VECTOR, "fb": anymal_d.MIRROR_FB_VECTOR}[kind]
    axial = {"lr": anymal_d.MIRROR_LR_AXIAL, "fb": anymal_d.MIRROR_FB_AXIAL}[kind]
    data = state.pipeline_state
    qpos = jnp.concatenate([data.qpos[:3] * vector, data.qpos[3:4], data.qpos[4:7] * axial,
                            symmetry.mirror_joints(data.qpos[7:], kind)])
    qvel = jnp.concatenate([data.qvel[:3] * vector, data.qvel[3:6] * axial,
                            symmetry.mirror_joints(data.qvel[6:], kind)])
    info = dict(state.info, target_pos=state.info["target_pos"] * vector[:2],
                target_heading=-state.info["target_heading"])
    return state.replace(pipeline_state=data.replace(qpos=qpos, qvel=qvel), info=info)


@pytest.fixture(scope="module")
def symmetric_flat_env(flat_env):
    """The flat env (a plane) with an exactly symmetric robot. The URDF's robot is symmetric only up
    to small terms: the base's CoM sits 1.6 cm behind its centre and its inertia has products, and
    the legs' products of inertia are not exact mirrors (LF thigh I_xy 0.000142, RF -0.000281). Here
    the base is centred and diagonal and every leg body is the mirror image of its LF partner.
    The contact solver is one that keeps mirror images exact, so that only a mirror map's error
    shows: the pyramidal cone run to convergence (20 iterations). The default elliptic cone is not
    exactly mirror-symmetric at contact events: its mirrored runs differ by up to 0.15 rad/s in joint
    velocity at a landing (front-back; 0.009 left-right at 4 iterations), against 1e-4 here."""
    config = copy.deepcopy(flat_env.config)
    config.sim.update(cone="pyramidal", iterations=20)
    env = envs.make("navigation", config)
    mj, m = env.mj_model, env.mjx_model
    base = mj.body("base").id
    ipos = np.array(mj.body_ipos)
    iquat = np.array(mj.body_iquat)
    inertia = np.array(mj.body_inertia)
    ipos[base, :2] = 0.0
    iquat[base] = [1.0, 0.0, 0.0, 0.0]
    inertia[base] = [0.251773, 1.467867, 1.533961]
    mirrors = {"RF": [anymal_d.MIRROR_LR_VECTOR], "LH": [anymal_d.MIRROR_FB_VECTOR],
               "RH": [anymal_d.MIRROR_LR_VECTOR, anymal_d.MIRROR_FB_VECTOR]}
    for leg, vectors in mirrors.items():
        for part in ("HIP", "THIGH", "SHANK"):
            source, target = mj.body(f"LF_{part}").id, mj.body(f"{leg}_{part}").id
            pos, quat = ipos[source].copy(), iquat[source].copy()
            for vector in vectors:  # a reflection M maps a rotation R to M R M
                pos = pos * vector
                quat = np.concatenate([quat[:1], quat[1:] * (vector * np.prod(vector))])
            ipos[target], iquat[target], inertia[target] = pos, quat, inertia[source]
    env.mjx_model = m.replace(body_ipos=jnp.asarray(ipos), body_iquat=jnp.asarray(iquat),
                              body_inertia=jnp.asarray(inertia))
    return env


@pytest.mark.parametrize("kind", ["lr", "fb"])
def test_mirrored_start_and_actions_give_the_mirrored_trajectory(symmetric_flat_env, kind):
    env = symmetric_flat_env
    step = jit_committed(env.step)
    state = env.reset(jax.random.PRNGKey(7))
    rng = np.random.default_rng(1)
    data = state.pipeline_state
    qpos = data.qpos.at[:2].set(0.0).at[3:7].set(jnp.array([1.0, 0.0, 0.0, 0.0]))
    qpos = qpos.at[7:].add(jnp.asarray(rng.uniform(-0.15, 0.15, 12), jnp.float32))
    qvel = data.qvel.at[:6].set(jnp.asarray(rng.uniform(-0.3, 0.3, 6), jnp.float32))
    state = state.replace(pipeline_state=data.replace(qpos=qpos, qvel=qvel))
    mirrored = _mirror_world(state, kind)
    actions = jnp.asarray(rng.uniform(-0.4, 0.4, (50, 12)), jnp.float32)  # one second
    worst = 0.0
    for action in actions:
        state = step(state, action)
        mirrored = step(mirrored, env.mirror_action(action, kind))
        expected = env.mirror_observation(state.obs, kind)
        worst = max(worst, float(jnp.max(jnp.abs(mirrored.obs - expected))))
    assert float(state.done) == 0.0
    assert worst < 2e-3, worst
