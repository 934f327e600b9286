"""The navigation env: shapes, auto-reset and curriculum, task rewards, terminations, velocity variant."""

from __future__ import annotations

import copy

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import envs
from envs import anymal_d, navigation, randomize
from terrains import scan, tiles
from tests.conftest import jit_committed


@pytest.fixture(scope="module")
def stones_batch(stones_env):
    return jit_committed(jax.vmap(stones_env.reset)), jit_committed(jax.vmap(stones_env.step))


@pytest.fixture(scope="module")
def stones_reset_on_band(stones_env):
    """Jitted: run eagerly, op by op, the curriculum test's one reset made it take 271 s on 2 cores
    (82 s jitted)."""
    return jit_committed(jax.vmap(stones_env.reset_on_band))


def test_reset_and_step_shapes_no_nan_and_auto_reset(stones_env, stones_batch):
    reset, step = stones_batch
    state = reset(jax.random.split(jax.random.PRNGKey(0), 4))
    assert state.obs.shape == (4, stones_env.observation_size) == (4, 450)
    assert state.obs.dtype == jnp.float32
    key = jax.random.PRNGKey(1)
    ended = 0
    for _ in range(150):  # episodes of 1-1.4 s: several auto-resets per env
        key, k = jax.random.split(key)
        previous = state
        state = step(state, jax.random.uniform(k, (4, 12), minval=-1.0, maxval=1.0))
        assert not bool(jnp.isnan(state.obs).any()) and not bool(jnp.isnan(state.reward).any())
        done = np.asarray(state.done) > 0
        if done.any():
            ended += int(done.sum())
            # The new episode starts at step 0 on its tile's spawn platform, with no last action.
            assert np.all(np.asarray(state.info["step"])[done] == 0)
            assert np.all(np.asarray(state.info["last_action"])[done] == 0)
            np.testing.assert_array_less(np.asarray(state.metrics["episode_time"])[done], 1.41)
        assert np.all(np.asarray(state.info["step"])[~done] ==
                      np.asarray(previous.info["step"])[~done] + 1)
    assert ended >= 4
    hist = np.asarray(state.metrics["level_hist"])
    assert hist.shape == (4, 2) and np.all(hist.sum(axis=1) == 1)


def test_each_foot_owns_its_heightfield_contact_slots(stones_env):
    """On the heightfield each foot sphere has `sim.sphere_contacts` slots, none shared."""
    slots = np.asarray(stones_env._foot_contacts)
    assert set(slots.sum(axis=1)) <= {0.0, 1.0}
    np.testing.assert_array_equal(slots.sum(axis=0), stones_env.config.sim.sphere_contacts)


def test_an_env_steps_with_its_own_collider_after_another_is_set(stones_env):
    """MJX's sphere-heightfield collider table is process-wide: an env built (or a test run)
    later with another collider or contact count must not change how this env's step traces."""
    from envs import hfield_contacts

    state = jax.eval_shape(stones_env.reset, jax.random.PRNGKey(0))
    slots = state.pipeline_state._impl.contact.dist.shape
    try:
        hfield_contacts.use("surface", 4 if stones_env.config.sim.sphere_contacts != 4 else 2)
        stepped = jax.eval_shape(stones_env.step, state, jnp.zeros(stones_env.action_size))
    finally:
        stones_env.use_collider()
    assert stepped.pipeline_state._impl.contact.dist.shape == slots


def test_curriculum_state_moves_with_the_rule(stones_batch, stones_reset_on_band):
    """Zero actions never reach the target. With a random-action baseline no robot can match (ratio
    10) a robot on band 1 stays there; with a baseline every robot matches (0) it is demoted."""
    _, step = stones_batch
    state = stones_reset_on_band(jax.random.split(jax.random.PRNGKey(2), 4), jnp.ones(4, jnp.int32))
    state.info["random_baseline"] = jnp.full((4, 2), 10.0)
    for i in range(80):
        state = step(state, jnp.zeros((4, 12)))
    assert np.all(np.asarray(state.info["band"]) == 1)
    state.info["random_baseline"] = jnp.zeros((4, 2))
    for i in range(80):
        state = step(state, jnp.zeros((4, 12)))
    assert np.all(np.asarray(state.info["band"]) == 0)
    assert np.all(np.asarray(state.info["frontier"]) == 0)


def test_the_env_demotes_by_its_configured_margin(stones_env):
    """`curriculum.demotion_margin` reaches the rule: a failed robot on band 1 that closed 15 % of
    its distance (ratio 0.85, random actions 0.95) stays with the paper's 0 and is demoted with 0.2."""
    info = {"band": jnp.array(1, jnp.int32), "random_baseline": jnp.array([0.9, 0.95])}
    outcome = (jnp.array(False), jnp.array(0.85), jax.random.PRNGKey(0))
    assert int(stones_env._next_band(info, *outcome)) == 1
    strict = copy.copy(stones_env)
    strict.config = copy.deepcopy(stones_env.config)
    strict.config.curriculum.demotion_margin = 0.2
    assert int(strict._next_band(info, *outcome)) == 0


def test_an_episode_below_the_frontier_leaves_it(stones_batch, stones_reset_on_band):
    """A robot whose episode is played on band 0 below its frontier 1 (a review episode) is not
    demoted by a failure that demotes (random-action baseline 0): its next episode is on 1."""
    _, step = stones_batch
    state = stones_reset_on_band(jax.random.split(jax.random.PRNGKey(3), 4), jnp.zeros(4, jnp.int32))
    state.info["frontier"] = jnp.ones(4, jnp.int32)
    state.info["random_baseline"] = jnp.zeros((4, 2))
    ended = np.zeros(4, bool)
    band, frontier = np.zeros(4, int), np.zeros(4, int)
    for i in range(75):  # episodes of 1-1.4 s: each ends once
        state = step(state, jnp.zeros((4, 12)))
        first = np.asarray(state.done, bool) & ~ended
        band[first] = np.asarray(state.info["band"])[first]
        frontier[first] = np.asarray(state.info["frontier"])[first]
        ended |= first
    assert np.all(ended) and np.all(band == 1) and np.all(frontier == 1)


def _stand_on_target(env, rng):
    """A reset state whose target is where the robot stands, facing the target heading."""
    state = env.reset(rng)
    info = dict(state.info)
    info["target_pos"] = state.pipeline_state.qpos[:2]
    info["target_heading"] = navigation.yaw_of(state.pipeline_state.qpos[3:7])
    return state.replace(info=info)


def test_standing_at_the_target_collects_the_full_tracking_rewards(flat_env, flat_step):
    state = _stand_on_target(flat_env, jax.random.PRNGKey(3))
    steps = int(round(5.0 / flat_env.dt))
    for _ in range(steps):
        state = flat_step(state, jnp.zeros(12))
    assert float(state.done) == 1.0 and float(state.metrics["fell"]) == 0.0
    assert float(state.metrics["success"]) == 1.0
    # Weights 10 and 5: the masked rewards integrate to the weight at zero error.
    assert float(state.metrics["sum/position_tracking"]) == pytest.approx(10.0, rel=2e-3)
    assert float(state.metrics["sum/heading_tracking"]) == pytest.approx(5.0, rel=2e-3)
    assert float(state.metrics["sum/termination"]) == 0.0
    assert float(state.metrics["arrived"]) == 1.0


def test_arrived_counts_a_robot_that_was_at_its_target_and_left_it(flat_env, flat_step):
    """`arrived` (within the success radius at some step) against `success` (there at the end):
    the training log tells a policy that walks on past its target from one that never gets there."""
    state = flat_step(_stand_on_target(flat_env, jax.random.PRNGKey(7)), jnp.zeros(12))
    assert bool(state.info["arrived"]) and float(state.metrics["arrived"]) == 1.0
    info = dict(state.info, target_pos=state.info["target_pos"] + jnp.array([4.0, 0.0]))
    state = state.replace(info=info)  # the target moves away, as if the robot walked on
    while not float(state.done):
        state = flat_step(state, jnp.zeros(12))
    assert float(state.metrics["success"]) == 0.0 and float(state.metrics["fell"]) == 0.0
    assert float(state.metrics["arrived"]) == 1.0
    assert not bool(state.info["arrived"])  # the fresh episode starts without
    retargeted = flat_env.retarget(state.replace(info=dict(state.info, arrived=jnp.array(True))),
                                   jnp.zeros(2), jnp.zeros(()), jnp.array(3.0))
    assert not bool(retargeted.info["arrived"])  # a new waypoint is not reached yet


def test_a_fall_is_penalised_once(flat_env, flat_step):
    state = flat_env.reset(jax.random.PRNGKey(4))
    data = state.pipeline_state
    # On its back, base on the floor (upright at that height the knee spheres would hold it up).
    qpos = data.qpos.at[2].set(0.08).at[3:7].set(jnp.array([0.0, 1.0, 0.0, 0.0]))
    state = flat_step(state.replace(pipeline_state=data.replace(qpos=qpos)), jnp.zeros(12))
    assert float(state.done) == 1.0 and float(state.metrics["fell"]) == 1.0
    weight = flat_env.config.rewards.termination.weight  # charged once, not x dt
    assert float(state.metrics["sum/termination"]) == pytest.approx(weight)
    assert int(state.info["step"]) == 0  # auto-reset into a fresh episode
    for _ in range(3):
        state = flat_step(state, jnp.zeros(12))
        assert float(state.metrics["sum/termination"]) == 0.0


def test_standing_for_the_whole_episode_beats_falling_at_once(flat_env, flat_step):
    """The incentive the first H100 run lacked: with the termination penalty scaled by dt (-4),
    standing still 4 m from the target (-5 s x 1/s of "Don't wait") was worse than falling."""
    state = flat_env.reset(jax.random.PRNGKey(6))
    info = dict(state.info)
    info["target_pos"] = state.pipeline_state.qpos[:2] + jnp.array([4.0, 0.0])
    state = state.replace(info=info)
    episode_return = 0.0
    for _ in range(flat_env.max_episode_steps):
        state = flat_step(state, jnp.zeros(12))
        episode_return += float(state.reward)
        if float(state.done):
            break
    assert float(state.metrics["fell"]) == 0.0 and float(state.metrics["success"]) == 0.0
    assert float(state.metrics["arrived"]) == 0.0
    fall = flat_env.config.rewards.termination.weight
    assert episode_return < fall * flat_env.dt  # standing: about -5, below the dt-scaled fall
    assert fall < 5.0 * episode_return  # and several times better than the fall as charged now


def test_move_in_direction_follows_the_training_iteration(flat_env, flat_step):
    state = flat_env.reset(jax.random.PRNGKey(5))
    data = state.pipeline_state
    toward = state.info["target_pos"] - data.qpos[:2]
    moving = data.replace(qvel=data.qvel.at[:2].set(toward / jnp.linalg.norm(toward)))
    early = flat_step(state.replace(pipeline_state=moving), jnp.zeros(12))
    assert float(early.metrics["sum/move_in_direction"]) > 0.5 * flat_env.dt
    info = dict(state.info, iteration=jnp.array(150))
    late = flat_step(state.replace(pipeline_state=moving, info=info), jnp.zeros(12))
    assert float(late.metrics["sum/move_in_direction"]) == 0.0


def test_randomization_ranges_and_switches():
    config = randomize.default_config()
    params = randomize.sample(jax.random.PRNGKey(0), config, 1.0)
    assert -5 <= float(params.added_mass) <= 5 and 0.5 <= float(params.friction) <= 1.25
    assert np.all(np.abs(np.asarray(params.com_bias)) == 0)  # off by default (on for BB)
    config.com_bias.enabled = True
    config.scan_drift.enabled = True
    params = randomize.sample(jax.random.PRNGKey(0), config, 1.0)
    assert -0.15 <= float(params.com_bias[0]) <= 0.15 and -0.1 <= float(params.com_bias[2]) <= 0.2
    assert 0 < float(jnp.max(jnp.abs(params.scan_drift))) <= 0.05
    for name in ("added_mass", "friction", "motor_strength", "com_bias", "scan_drift"):
        config[name].enabled = False
    params = randomize.sample(jax.random.PRNGKey(0), config, 0.8)
    assert float(params.friction) == pytest.approx(0.8) and float(params.added_mass) == 0.0
    assert np.all(np.asarray(params.motor_strength) == 1.0)


def test_bad_configs_name_the_problem():
    config = envs.default_config("navigation")
    config.terrain.update(name="flat", tile_size=2.0)
    config.rewards.positon_tracking = dict(weight=1.0)
    with pytest.raises(ValueError, match="positon_tracking"):
        envs.make("navigation", config)
    config = envs.default_config("navigation")
    config.curriculum.mode = "easy"
    with pytest.raises(ValueError, match="curriculum.mode 'easy'"):
        envs.make("navigation", config)
    config.curriculum.mode = "relaxed"
    config.curriculum.review_fraction = 1.0
    with pytest.raises(ValueError, match=r"review_fraction must be in \[0, 1\), got 1.0"):
        envs.make("navigation", config)
    config.curriculum.review_fraction = 0.0
    config.curriculum.demotion_margin = -0.1
    with pytest.raises(ValueError, match=r"demotion_margin must be in \[0, 1\), got -0.1"):
        envs.make("navigation", config)
    with pytest.raises(ValueError, match="unknown env 'walk'"):
        envs.make("walk", config)


def test_velocity_variant_tracks_a_command():
    config = envs.default_config("velocity")
    config.terrain.update(name="flat", tile_size=4.0)
    env = envs.make("velocity", config)
    assert env.observation_size == 448
    state = env.reset(jax.random.PRNGKey(0))
    command = np.asarray(state.obs[-3:])
    assert command[0] == pytest.approx(0.8, abs=0.11)  # 0.8 m/s forward, up to the obs noise
    state = jax.jit(env.step)(state, jnp.zeros(12))
    assert "sum/tracking_lin_vel" in state.metrics and not bool(jnp.isnan(state.obs).any())


def test_a_simulation_blowup_ends_the_episode_with_only_the_termination_penalty(flat_env, flat_step):
    state = flat_env.reset(jax.random.PRNGKey(6))
    data = state.pipeline_state
    state = state.replace(pipeline_state=data.replace(qvel=data.qvel.at[6:].set(1e6)))
    state = flat_step(state, jnp.zeros(12))
    assert float(state.done) == 1.0 and float(state.metrics["blowup"]) == 1.0
    assert float(state.metrics["success"]) == 0.0 and float(state.metrics["distance_ratio"]) == 1.0
    nonzero = {k: float(v) for k, v in state.metrics.items() if k.startswith("sum/") and float(v)}
    assert nonzero == {"sum/termination": pytest.approx(flat_env.config.rewards.termination.weight)}
    assert float(jnp.max(jnp.abs(state.obs))) <= 100.0


def test_standing_on_low_friction_has_no_contact_chatter(flat_env, flat_step):
    """The default stance under PD pushes the feet outward with ~0.5 x their load, so at friction 0.6
    (the randomization spans 0.5-1.25) it still holds: once settled the robot stays up and no foot
    reports more than the contact-force threshold (700 N, 1.4 x the robot's weight). On the
    pyramidal cone with 4 solver iterations the feet chattered here with up to 2.5 kN and the robot
    sank to a 0.34 m base height."""
    state = flat_env.reset(jax.random.PRNGKey(5))
    info = dict(state.info)
    info["physics"] = info["physics"]._replace(friction=jnp.float32(0.6))
    state = state.replace(info=info)
    for _ in range(25):
        state = flat_step(state, jnp.zeros(12))
    settled = float(state.metrics["sum/contact_force"])
    for _ in range(100):
        state = flat_step(state, jnp.zeros(12))
    assert float(state.done) == 0.0 and float(state.info["step"]) == 125
    assert float(state.pipeline_state.qpos[2]) > 0.5
    assert float(state.metrics["sum/contact_force"]) == settled
    # The feet carry the robot: each contact slot's force is counted on its own foot, once. The
    # magnitudes hold the stance's outward friction too (~0.5 x the load: 1.12 x the weight).
    feet = np.asarray(flat_env._feet_force(flat_env.mjx_model, state.pipeline_state))
    weight = float(flat_env.mj_model.body_subtreemass[0]) * 9.81
    assert weight < feet.sum() < 1.15 * weight
    np.testing.assert_array_less(0.15 * weight, feet)
    slots = np.asarray(flat_env._foot_contacts)
    assert set(slots.sum(axis=1)) <= {0.0, 1.0}
    per_foot = slots.sum(axis=0)  # one plane contact each here; `sim.sphere_contacts` on a field
    assert per_foot.min() == per_foot.max() >= 1


def test_spawn_keeps_the_footprint_on_the_platform_and_the_lowest_foot_just_above_the_terrain(
        stones_env, stones_reset_on_band):
    """The spawn jitter keeps every foot's centre on the spawn platform and the lowest foot starts
    `spawn_clearance` above the terrain under it (none sunk into it). Before the bound, and on
    the former 1.2 m platform, feet stood up to 0.2 m past its edge (5 of 128 over a gap)."""
    n = 64
    state = stones_reset_on_band(jax.random.split(jax.random.PRNGKey(7), n), jnp.ones(n, jnp.int32))
    feet = np.asarray(state.pipeline_state.site_xpos[:, stones_env._foot_sites])  # [n, 4, 3]
    centres = np.asarray(stones_env._tile_centres)[1, np.asarray(state.info["variant"])]
    offset = np.abs(feet[..., :2] - centres[:, None, :])
    assert offset.max() <= 0.5 * tiles.SPAWN_SIZE
    ground = np.asarray(scan.height_at(stones_env.hmap, jnp.asarray(feet[..., :2])))
    lowest = (feet[..., 2] - anymal_d.FOOT_RADIUS - ground).min(axis=1)
    np.testing.assert_allclose(lowest, stones_env.config.task.spawn_clearance, atol=1e-4)
    # The jitter still moves the robots where the footprint leaves room.
    assert np.ptp(np.asarray(state.pipeline_state.qpos[:, 0]) - centres[:, 0]) > 0.1


def test_feet_push_is_a_force_at_each_foot_and_pushes_the_robot(flat_env, flat_step):
    """`push_feet`'s wrench on each shank (force, moment about its centre of mass) is MuJoCo's
    force at the foot; applied for 0.2 s it moves the standing robot along the force."""
    state = flat_env.reset(jax.random.PRNGKey(5))
    force = np.array([0.0, 150.0, 0.0])
    pushed = flat_env.push_feet(state, jnp.asarray(force))
    model = flat_env.mj_model
    data = mujoco.MjData(model)
    data.qpos[:] = np.asarray(state.pipeline_state.qpos)
    mujoco.mj_forward(model, data)
    wrench = np.asarray(pushed.pipeline_state.xfrc_applied)
    for site, body in zip(flat_env._foot_sites, flat_env._foot_bodies):
        at_foot, as_wrench = np.zeros(model.nv), np.zeros(model.nv)
        mujoco.mj_applyFT(model, data, force, np.zeros(3), data.site_xpos[site], body, at_foot)
        mujoco.mj_applyFT(model, data, wrench[body, :3].astype(np.float64),
                          wrench[body, 3:].astype(np.float64), data.xipos[body], body, as_wrench)
        np.testing.assert_allclose(as_wrench, at_foot, atol=1e-3)
    assert np.count_nonzero(np.abs(wrench).sum(axis=1)) == 4
    for _ in range(10):
        state, pushed = flat_step(state, jnp.zeros(12)), flat_step(pushed, jnp.zeros(12))
    moved = float(pushed.pipeline_state.qpos[1] - state.pipeline_state.qpos[1])
    assert moved > 0.02, moved


def test_retarget_sets_the_command_and_the_clock(flat_env, flat_step):
    state = flat_env.reset(jax.random.PRNGKey(6))
    for _ in range(3):
        state = flat_step(state, jnp.zeros(12))
    qpos = np.asarray(state.pipeline_state.qpos)
    yaw = float(navigation.yaw_of(qpos[3:7]))
    target = qpos[:2] + np.array([np.cos(yaw), np.sin(yaw)]) * 1.5  # 1.5 m straight ahead
    state = flat_env.retarget(state, jnp.asarray(target), jnp.asarray(yaw + 0.5), 0.4)
    blocks = dict(zip([name for name, _ in navigation.LAYOUT],
                      np.split(np.asarray(state.obs),
                               np.cumsum([size for _, size in navigation.LAYOUT])[:-1])))
    np.testing.assert_allclose(blocks["target_pos"], [1.5, 0.0], atol=1e-4)
    np.testing.assert_allclose(blocks["target_heading"], [np.cos(0.5), np.sin(0.5)], atol=1e-4)
    np.testing.assert_allclose(blocks["time_left"], [0.4], atol=1e-5)
    for step in range(1, 21):  # the episode now ends when the 0.4 s run out
        state = flat_step(state, jnp.zeros(12))
        assert float(state.done) == float(step == 20)
