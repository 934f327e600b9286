"""The run scripts end to end at `tiny` size: train, checkpoint, resume, finetune, and bad input."""

from __future__ import annotations

import copy
import gzip
import json
import os
import pathlib
import signal
import subprocess
import sys
import types

import jax
import pytest

from agents import checkpoint, runner
import envs
from configs import bb, s2, sb, se
from tests.conftest import ROOT, load_script


def equal(a, b) -> bool:
    """Whether two pytrees of arrays hold the same values, leaf by leaf."""
    return all(jax.tree.leaves(jax.tree.map(lambda x, y: bool((x == y).all()), a, b)))


@pytest.fixture(scope="module")
def tiny_generalist(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("generalist")
    lines = []
    runner.run(se.get_config("tiny"), workdir, log=lines.append)
    return workdir, lines


def test_tiny_generalist_trains_logs_checkpoints_and_resumes(tiny_generalist):
    workdir, lines = tiny_generalist
    assert any(line.startswith("random-action baseline per band") for line in lines)
    progress = [line for line in lines if line.startswith("it ")]
    assert len(progress) == 3 and "ETA" in progress[-1] and "level" in progress[-1]
    assert not any("compiled again" in line for line in lines)  # the real env, 2 devices
    records = [json.loads(line) for line in (workdir / "metrics.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in records] == [1, 2, 3]
    assert all(k in records[-1] for k in ("loss/rnd_loss", "reward/intrinsic_per_step",
                                          "level/mean", "episode/success"))
    for record in records:  # per-level outcomes: the ended episodes split over the levels
        assert sum(record["level/episodes"]) == pytest.approx(record["episodes"])
        overall = sum(s * n for s, n in zip(record["level/fell"], record["level/episodes"]) if n)
        assert overall == pytest.approx(record["episode/fell"] * record["episodes"], abs=1e-4)
    assert sorted(p.name for p in (workdir / "checkpoints").iterdir()) == ["2", "3"]
    config = se.get_config("tiny")
    config.run.update(num_iterations=6, time_limit_minutes=1e-9)  # resume; stop after one
    more = []
    runner.run(config, workdir, log=more.append)
    steps_per_iteration = config.ppo.num_envs * config.ppo.unroll_length
    assert more[0] == (f"resumed {workdir / 'checkpoints'} at iteration 3 "
                       f"({3 * steps_per_iteration / 1e6:.2f}M env-steps)")
    # conftest's fake devices; "auto" is float32 on the CPU
    assert more[1] == "training on 2 cpu device(s), 4 envs each, hidden layers in float32"
    assert more[2].split(" |")[0] == "it 4/6" and more[3].startswith("time limit")
    assert more[2].endswith("ETA 0m00s (time limit)")  # the limit ends it before iteration 6
    assert "4" in {p.name for p in (workdir / "checkpoints").iterdir()}
    # The env-step count travels in the checkpoint (a resume at another env count continues it).
    records = [json.loads(line) for line in (workdir / "metrics.jsonl").read_text().splitlines()]
    assert records[-1]["env_steps"] == 4 * steps_per_iteration
    assert checkpoint.read_meta(workdir / "checkpoints", 4)[1]["env_steps"] == 4 * steps_per_iteration
    assert checkpoint.read_meta(workdir / "checkpoints", 4)[1]["compute_dtype"] == "float32"
    config.run.update(num_iterations=8, time_limit_minutes=0.0)  # stopped by SIGTERM: saves

    def stop_after_five(line):
        more.append(line)
        if line.startswith("it 5/"):
            os.kill(os.getpid(), signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        runner.run(config, workdir, log=stop_after_five)
    assert more[-1] == "interrupted: saving iteration 5"
    assert "5" in {p.name for p in (workdir / "checkpoints").iterdir()}
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # handler restored


def test_a_checkpoint_without_its_env_step_count_is_refused_for_resume():
    assert runner.env_steps_of({"env_steps": 123}, "ckpt") == 123
    with pytest.raises(ValueError, match="ckpt has no env_steps.*new workdir.*--init ckpt"):
        runner.env_steps_of({"config": {}}, "ckpt")


def test_the_generalist_config_holds_its_measured_departures_in_every_variant():
    table = envs.default_config("navigation").rewards
    for variants in ("proposed", "no_curiosity,no_augmentation"):
        config = se.get_config(variants)
        assert config.env.rewards.move_in_direction.iterations == se.WHOLE_RUN
        assert config.ppo.discount == 0.995 and config.ppo.entropy_coef == 0.0
        assert config.rnd.pays_after_arrival is False
    assert table.move_in_direction.iterations == 150  # the paper's, kept for the specialists
    for specialist in (s2.get_config(), bb.get_config()):
        # They finetune the generalist's critic, so they keep its PPO settings.
        assert specialist.ppo.discount == 0.995 and specialist.ppo.entropy_coef == 0.0
        assert specialist.env.rewards.move_in_direction.iterations == 150
        # The measured departures of Stones-2Rows and Balance-Beams (configs/common.py).
        assert specialist.env.curriculum.review_fraction == 0.3
        assert specialist.env.curriculum.demotion_margin == 0.2
        assert specialist.rnd.pays_after_arrival is False
    sb_config = sb.get_config()  # Stepping-Beams keeps the paper's
    assert sb_config.env.curriculum.review_fraction == 0.0
    assert sb_config.env.curriculum.demotion_margin == 0.0
    assert sb_config.rnd.pays_after_arrival is True
    assert se.get_config("velocity").rnd.pays_after_arrival is True  # no target to arrive at
    with pytest.raises(ValueError, match="'velocity' variant .* generalist's ablation"):
        s2.get_config("tiny,velocity")


@pytest.mark.parametrize("module", [s2, bb, sb])
def test_specialist_configs_override_the_paper_settings(module):
    config = module.get_config()
    env = config.env
    assert env.task.direction == "x"
    if module is sb:  # the table's weights (the generalist's own departures stay in configs/se.py)
        assert env.rewards == envs.default_config("navigation").rewards
        assert env.task.target_distance == (2.5, 4.0) and config.run.num_iterations == 1000
        return
    assert env.rewards.position_tracking.weight == 25.0 and env.rewards.position_tracking.duration == 4
    assert env.rewards.heading_tracking.weight == 12.0 and env.rewards.heading_tracking.radius == 2.5
    assert env.rewards.aggressive_motion.weight == -5.0 and env.rewards.stand_pose.weight == -5.0
    assert env.randomize.scan_drift.enabled
    if module is bb:
        assert env.randomize.scan_drift.range == 0.025 and env.randomize.com_bias.enabled
        assert env.rewards.torque.weight == -0.00002
        assert env.rewards.torque_limit.weight == -0.5 and env.rewards.torque_limit.fraction == 0.8
        assert env.task.episode_length == (8.0, 10.0) and config.run.num_iterations == 3000
    else:
        assert env.randomize.scan_drift.range == 0.05 and not env.randomize.com_bias.enabled
        assert env.task.episode_length == (6.0, 8.0) and config.run.num_iterations == 2000


def test_specialist_finetunes_from_the_tiny_generalist(tiny_generalist, tmp_path):
    generalist, _ = tiny_generalist
    lines = []
    config = s2.get_config("tiny")
    config.run.num_iterations = 1
    runner.run(config, tmp_path, init=str(generalist / "checkpoints"), log=lines.append)
    assert lines[0].startswith(f"initialised actor, critic, normalizer, RND and optimizer from "
                               f"{generalist}")
    assert any(line.startswith("it 1/1") for line in lines)


def test_a_specialist_keeps_the_generalists_optimizer_and_adaptive_learning_rate(tiny_generalist):
    generalist, _ = tiny_generalist
    ckpt = str(generalist / "checkpoints")
    config = s2.get_config("tiny")
    config.ppo.learning_rate = 5e-4  # not 1e-3 x 1.5^k, so never the generalist's adapted rate
    env = envs.make(config.env_name, config.env)
    trainer = runner.Trainer(env, config)
    meta = checkpoint.meta_of(config, env.observation_size, env.action_size)
    fresh = trainer.init(jax.random.PRNGKey(1))
    step, saved_meta = checkpoint.read_meta(ckpt)
    _, saved, _ = checkpoint.restore(ckpt, runner.checkpoint_template(fresh, saved_meta), step)
    saved = saved["training"]
    state, init_step, _, _ = runner.initial_state_from(ckpt, trainer, fresh, meta)
    assert init_step == step and int(saved.iteration) == step and int(state.iteration) == 0
    assert float(state.learning_rate) == float(saved.learning_rate)
    assert float(state.learning_rate) != pytest.approx(config.ppo.learning_rate)
    assert equal(state.optimizer_state, saved.optimizer_state)
    assert not equal(fresh.optimizer_state, saved.optimizer_state)  # the moments are not zeros
    config.ppo.schedule = "fixed"  # a fixed rate is the config's, whatever the generalist's was
    fixed, _, _, _ = runner.initial_state_from(ckpt, runner.Trainer(env, config), fresh, meta)
    assert float(fixed.learning_rate) == pytest.approx(config.ppo.learning_rate)


def test_a_slim_checkpoint_keeps_all_but_the_adam_moments_and_overwrites_nothing(
        tiny_generalist, tmp_path):
    generalist, _ = tiny_generalist
    ckpt, slim_dir = str(generalist / "checkpoints"), str(tmp_path / "slim")
    slim_checkpoint = load_script("slim_checkpoint")
    step = slim_checkpoint.slim(ckpt, slim_dir)
    saved_step, saved_meta = checkpoint.read_meta(ckpt)
    assert step == saved_step and checkpoint.read_meta(slim_dir) == (step, dict(
        saved_meta, optimizer_reset=True))
    config = se.get_config("tiny")
    env = envs.make(config.env_name, config.env)
    trainer = runner.Trainer(env, config)
    template = runner.checkpoint_template(trainer.init(jax.random.PRNGKey(1)), saved_meta)
    _, saved, _ = checkpoint.restore(ckpt, template, step)
    _, slim, _ = checkpoint.restore(slim_dir, template, step)
    assert equal(slim["curriculum"], saved["curriculum"])
    kept = lambda s: s.replace(optimizer_state=None)
    assert equal(kept(slim["training"]), kept(saved["training"]))
    moments = lambda s: [x for x in jax.tree.leaves(s.optimizer_state) if x.ndim > 0]
    assert all(bool((x == 0).all()) for x in moments(slim["training"]))
    assert not all(bool((x == 0).all()) for x in moments(saved["training"]))
    assert int(slim["training"].optimizer_state[1].count) == 0
    assert "Adam moments were reset" in runner._optimizer_note(checkpoint.read_meta(slim_dir)[1])
    assert runner._optimizer_note(saved_meta) == ""
    with pytest.raises(FileExistsError, match=f"already holds step {step}"):
        slim_checkpoint.slim(ckpt, slim_dir)


def test_a_finetune_may_start_a_predictor_of_another_size_and_keeps_the_rest(tiny_generalist):
    generalist, _ = tiny_generalist
    ckpt = str(generalist / "checkpoints")
    config = se.get_config("tiny")
    config.rnd.predictor_hidden_sizes = (24, 8)  # the checkpoint's is (16,)
    env = envs.make(config.env_name, config.env)
    trainer = runner.Trainer(env, config)
    meta = checkpoint.meta_of(config, env.observation_size, env.action_size)
    fresh = trainer.init(jax.random.PRNGKey(1))
    state, step, new_sizes, _ = runner.initial_state_from(ckpt, trainer, fresh, meta)
    assert new_sizes == ([16], [24, 8])
    template = runner.with_predictor(fresh, trainer.rnd.predictor, (16,), trainer.rnd.input_size)
    _, saved, _ = checkpoint.restore(ckpt, runner.checkpoint_template(
        template, checkpoint.read_meta(ckpt)[1]), step)
    saved = saved["training"]
    assert equal(state.rnd_predictor_params, fresh.rnd_predictor_params)
    assert state.rnd_predictor_params["params"]["Dense_1"]["kernel"].shape == (24, 8)
    for kept in ("policy_params", "value_params", "rnd_target_params", "normalizer"):
        assert equal(getattr(state, kept), getattr(saved, kept)), kept
    adam, saved_adam = state.optimizer_state[1].inner_state[0], saved.optimizer_state[1].inner_state[0]
    assert equal(adam.mu[:2], saved_adam.mu[:2]) and equal(adam.nu[:2], saved_adam.nu[:2])
    assert not equal(adam.mu[:2], fresh.optimizer_state[1].inner_state[0].mu[:2])
    assert all(not leaf.any() for leaf in jax.tree.leaves((adam.mu[2], adam.nu[2])))
    assert int(adam.count) == int(saved_adam.count)
    config.rnd.target_hidden_sizes = (32,)  # the target must stay the checkpoint's
    with pytest.raises(ValueError, match=r"rnd.target_hidden_sizes: checkpoint has \[16\], "
                                         r"config needs \[32\]"):
        runner.initial_state_from(ckpt, trainer, fresh, checkpoint.meta_of(
            config, env.observation_size, env.action_size))


def test_a_checkpoint_of_another_shape_is_refused(tiny_generalist, tmp_path):
    generalist, _ = tiny_generalist
    config = s2.get_config("tiny")
    config.ppo.policy_hidden_sizes = (64, 64)
    with pytest.raises(ValueError, match=r"policy_hidden_sizes: checkpoint has \[32, 32\], "
                                         r"config needs \[64, 64\]"):
        runner.run(config, tmp_path, init=str(generalist / "checkpoints"))
    with pytest.raises(FileNotFoundError, match="no checkpoint directory"):
        runner.run(s2.get_config("tiny"), tmp_path / "b", init=str(tmp_path / "nothing"))


def test_a_wrong_config_key_fails_before_anything_is_built():
    result = subprocess.run(
        [sys.executable, "run_generalist.py", "--config", "configs/se.py:tiny",
         "--config.ppo.num_env=3"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0 and 'Did you mean "num_envs"' in result.stderr
    result = subprocess.run(
        [sys.executable, "run_generalist.py", "--config", "configs/se.py:huge"], cwd=ROOT,
        capture_output=True, text=True, timeout=300)
    assert result.returncode != 0 and "unknown config variant(s) ['huge']" in result.stderr


def test_a_loaded_policy_samples_only_when_asked_and_the_gait_check_diagnostics(
        tiny_generalist):
    import jax
    import jax.numpy as jnp
    import numpy as np

    import evaluate
    from agents import networks
    from envs import navigation, symmetry

    ckpt = str(tiny_generalist[0] / "checkpoints")
    _, mean = evaluate.load_policy(ckpt)
    _, sampled = evaluate.load_policy(ckpt, deterministic=False)
    config, trainer, training = evaluate.load_training(ckpt)
    size = sum(n for _, n in navigation.LAYOUT)
    obs = np.random.default_rng(0).normal(size=(6, 3, size)).astype(np.float32)
    key = jax.random.PRNGKey(1)
    # The loaded trainer prices curiosity as training did: the checkpoint's weight per step.
    actions = np.random.default_rng(1).normal(size=(6, 3, 12)).astype(np.float32)
    error = trainer.rnd.error(training.rnd_predictor_params, training.rnd_target_params,
                              training.normalizer, obs, actions)
    np.testing.assert_allclose(trainer.intrinsic_reward(training, obs, actions),
                               config.rnd.reward_weight * np.asarray(error), rtol=1e-6)
    # A rollout's curiosity: every step with rnd.pays_after_arrival=True (the paper's, the agent's
    # default); with False (the generalist's, kept in its checkpoint) none from the step after
    # which the env's "arrived" is set (robot 1 from step 2, robot 2 never).
    assert config.rnd.pays_after_arrival is False

    def paying(after_arrival: bool):
        variant = copy.copy(trainer)
        variant.config = copy.deepcopy(trainer.config)
        variant.config.rnd.pays_after_arrival = after_arrival
        return variant

    arrived = np.zeros((6, 3), np.float32)
    arrived[2:, 1] = 1.0
    rollout = dict(obs=obs, action=actions, reward=np.zeros((6, 3), np.float32),
                   metrics={"arrived": arrived})
    full = np.asarray(trainer.intrinsic_reward(training, obs, actions))
    np.testing.assert_allclose(paying(True).curiosity(training, rollout), full, rtol=1e-6)
    strict = paying(False)
    stopped = np.asarray(strict.curiosity(training, rollout))
    np.testing.assert_allclose(stopped[:, [0, 2]], full[:, [0, 2]], rtol=1e-6)
    np.testing.assert_allclose(stopped[:2, 1], full[:2, 1], rtol=1e-6)
    assert np.all(stopped[2:, 1] == 0.0) and np.all(full[2:, 1] > 0.0)
    with pytest.raises(ValueError, match="needs the env's per-step metric 'arrived'"):
        strict.curiosity(training, dict(rollout, metrics={}))
    np.testing.assert_array_equal(mean(obs[0]), mean(obs[0], key))
    np.testing.assert_array_equal(sampled(obs[0], key), sampled(obs[0], key))
    assert not np.allclose(sampled(obs[0], key), mean(obs[0]))

    gait_check = load_script("gait_check")
    # Two steps in each window of time left; the third robot's episode ends after step 3.
    time_left = gait_check._block(navigation.LAYOUT, "time_left")
    obs[..., time_left] = np.array([5.0, 4.5, 3.0, 2.5, 1.0, 0.5])[:, None, None]
    rewards = np.ones((6, 3), np.float32)
    acting = np.ones((6, 3), bool)
    acting[4:, 2] = False
    returns = gait_check.discounted_returns(rewards, acting, 0.5)
    np.testing.assert_allclose(returns[:, 0], [1.96875, 1.9375, 1.875, 1.75, 1.5, 1.0])
    np.testing.assert_allclose(returns[:, 2], [1.875, 1.75, 1.5, 1.0, 0.0, 0.0])
    rows = gait_check.critic_report(trainer, training, navigation.LAYOUT, obs, rewards, acting,
                                    0.5, [0.0, 2.0])
    assert [(r["time_left_s"], r["steps"]) for r in rows] == [("4-inf", 6), ("2-4", 6), ("0-2", 4)]
    assert rows[2]["return"] == pytest.approx(np.mean([1.5, 1.0] * 2))
    assert {"value_target_0m_ahead", "value_target_2m_ahead"} <= set(rows[0])
    assert rows[0]["value_target_0m_ahead"] != rows[0]["value_target_2m_ahead"]

    # Returns by term, read at each robot's last acting step (robot 2's is step 3).
    sums = {"position_tracking": np.cumsum(np.ones((6, 3)), axis=0),
            "termination": np.zeros((6, 3))}
    sums["termination"][3:, 2] = -50.0
    split = gait_check.returns_report(sums, acting, np.array([True, False, False]))
    assert split["reached"] == {"robots": 1, "position_tracking": 6.0, "termination": 0.0,
                                "return": 6.0}
    assert split["not_reached"] == {"robots": 2, "position_tracking": 5.0, "termination": -25.0,
                                    "return": -20.0}
    assert split["all"]["robots"] == 3 and split["all"]["return"] == pytest.approx(-34.0 / 3)

    # An actor whose mean is 0 everywhere (and whose std is the same for all joints) is symmetric:
    # no asymmetry, no mirrored pair outside the clip range; the trained tiny actor is not.
    mirrors = types.SimpleNamespace(
        mirror_observation=lambda o, kind: symmetry.mirror_observation(o, navigation.LAYOUT, kind),
        mirror_action=symmetry.mirror_joints)
    states = obs.reshape(-1, size)
    fresh = trainer.init(jax.random.PRNGKey(0))
    zero_mean = fresh.replace(policy_params=networks.scale_mean_layer(fresh.policy_params, 0.0))
    symmetric = gait_check.symmetry_report(trainer, zero_mean, mirrors, states, key, 0.2)
    assert set(symmetric) == {"lr", "fb", "both"}
    assert all(r == {"mean_asymmetry_in_std": 0.0, "clipped_before_update": 0.0}
               for r in symmetric.values())
    trained = gait_check.symmetry_report(trainer, training, mirrors, states, key, 0.2)
    assert all(r["mean_asymmetry_in_std"] > 0.0 and 0.0 <= r["clipped_before_update"] <= 1.0
               for r in trained.values())

    # Pits (1 m below the stones) vanish from the scan; the stones' heights stay.
    scan = gait_check._block(navigation.LAYOUT, "height_scan")
    heights = np.full((2, scan.stop - scan.start), 0.55, np.float32)
    heights[0, :3] = [1.55, 0.60, 0.50]
    shown = np.zeros((2, size), np.float32)
    shown[:, scan] = heights
    hidden = np.asarray(gait_check.hide_pits(jnp.asarray(shown), scan))[:, scan]
    np.testing.assert_allclose(hidden[0, :3], [0.55, 0.60, 0.50])
    np.testing.assert_array_equal(hidden[1], heights[1])
    # A sphere's clearance is its distance to the surface's triangles less its radius. A stone for
    # x >= 0.12 m (2 cm cells) rises 0.5 m over the cell before it, the line z = 25 (x - 0.1): a
    # 6 cm sphere 1 cm above the stone top clears it by 0.01, 1 cm into it by -0.01; one beside
    # that wall at (0.07, 0.3) is |25 (0.07 - 0.1) - 0.3| / sqrt(626) from it; one 7 cm above the
    # pit floor clears it by 0.01. A foot whose side rests on the edge of a stone 1 m high (as
    # between a stone and a pit), its centre 2.95 cm beside the edge and 0.6 mm above the top,
    # touches it 2 mm deep, though the stone reaches only 2 mm into its disk.
    from terrains import scan as terrain_scan
    ground = np.zeros((11, 11), np.float32)
    ground[:, 6:] = 0.5
    hmap = terrain_scan.HeightMap(jnp.asarray(ground), jnp.zeros(2), 0.02)
    centres = np.array([[0.16, 0.1, 0.57], [0.16, 0.1, 0.55], [0.07, 0.1, 0.3], [0.02, 0.1, 0.07]])
    np.testing.assert_allclose(np.asarray(gait_check.clearance(hmap, jnp.asarray(centres), 0.06)),
                               [0.01, -0.01, 1.05 / np.sqrt(626) - 0.06, 0.01], atol=1e-6)
    np.testing.assert_array_equal(gait_check.unreachable(hmap, centres, 0.06, chunk=3),
                                  [True, False, False, True])
    edge = terrain_scan.HeightMap(jnp.asarray(2 * ground), jnp.zeros(2), 0.02)
    foot = jnp.array([[0.12 - 0.0295, 0.1, 1.0006]])
    np.testing.assert_allclose(np.asarray(gait_check.clearance(edge, foot, 0.0315)),
                               [np.hypot(0.0295, 0.0006) - 0.0315], atol=1e-6)
    # Footsteps, dt 0.1 s: robot 0's first foot swings twice (0.3 m and 0.08 m, apexes 5 and 2 cm,
    # 0.2 and 0.1 s) and slides 2 cm in one stance step; its other feet stand. Robot 1 dies after
    # 3 steps in the middle of a swing, which does not count.
    feet_clearance = np.zeros((8, 2, 4), np.float32)
    feet_clearance[[2, 3, 6], 0, 0] = 0.05
    feet_clearance[2, 1, 0] = 0.05
    feet = np.zeros((8, 2, 4, 3), np.float32)
    feet[:, 0, 0, 0] = [0.0, 0.0, 0.1, 0.2, 0.3, 0.32, 0.36, 0.4]
    feet[:, 0, 0, 2] = [0.03, 0.03, 0.06, 0.08, 0.03, 0.03, 0.05, 0.03]
    alive = np.ones((8, 2), bool)
    alive[3:, 1] = False
    # Robot 0's second foot is 8 cm down in a gap for two steps, 3 cm for one (not counted).
    gap = np.zeros((8, 2, 4), np.float32)
    gap[[4, 5, 6], 0, 1] = [0.08, 0.08, 0.03]
    steps = gait_check.footstep_report(feet, feet_clearance, gap, alive, 0.1)
    assert steps["foot_steps_in_gap"] == pytest.approx(2 / 44)
    assert steps["robot_steps_with_a_foot_in_gap"] == pytest.approx(2 / 11)
    assert steps["swings"] == 2
    assert steps["duty_factor"] == pytest.approx(40 / 44)
    assert steps["touchdowns_per_foot_second"] == pytest.approx(2 / 4.4)
    np.testing.assert_allclose(steps["step_length_m_p50_p90"], [0.19, 0.278], atol=1e-6)
    np.testing.assert_allclose(steps["apex_m_p50_p90"], [0.035, 0.047], atol=1e-6)
    np.testing.assert_allclose(steps["swing_s_p50_p90"], [0.15, 0.19], atol=1e-6)
    assert steps["stance_slip_m_per_s"] == pytest.approx(0.2 / 30, rel=1e-5)
    # The first pit run on each robot's line to its target: a 6 cm pit (x 0.09-0.15 m below the
    # threshold) crossed, a line on flat ground, a line that ends in the pit.
    ground = np.zeros((11, 11), np.float32)
    ground[:, 5:8] = -1.0
    hmap = terrain_scan.HeightMap(jnp.asarray(ground), jnp.zeros(2), 0.02)
    start = np.array([[0.02, 0.1], [0.02, 0.02], [0.02, 0.1]])
    target = np.array([[0.2, 0.1], [0.06, 0.02], [0.12, 0.1]])
    near, widths = gait_check.first_gap(hmap, start, target)
    # A foot 6 cm below the stones' top over that pit is 6 cm into the gap; one above the stones'
    # level over it, or one on a stone, is not in it.
    np.testing.assert_allclose(np.asarray(gait_check.gap_depth(hmap, jnp.array(
        [[0.12, 0.1, -0.06], [0.12, 0.1, 0.05], [0.02, 0.1, -0.06]]))), [0.06, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(widths, [0.06, 0.0, 0.03], atol=0.011)
    np.testing.assert_allclose(near, [0.08, np.inf, 0.08], atol=0.011)
    # Who crossed the first gap (far edge 1 m out; robot 3 has none), and their returns.
    along = np.array([[0.2, 0.5, 0.1, 2.0], [1.4, 0.9, 0.2, 2.0], [1.0, 0.9, 0.3, 2.0]])
    acting = np.array([[1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 0, 1]], bool)
    rewards = np.array([[1.0, 1.0, 1.0, 5.0], [2.0, 0.0, -50.0, 5.0], [3.0, 1.0, 9.0, 5.0]])
    fell = np.array([False, False, True, False])
    crossing = gait_check.crossing_report(along, acting, fell, np.array([True, False, False, True]),
                                          np.array([1.0, 1.0, 1.0, np.inf]), rewards, 0.5)
    assert crossing["crossed"] == {"robots": 1, "return": 6.0, "discounted_return": 2.75,
                                   "reached": 1.0}
    assert crossing["stayed"] == {"robots": 1, "return": 2.0, "discounted_return": 1.25,
                                  "reached": 0.0}
    assert crossing["fell_before_crossing"]["return"] == -49.0
    report = gait_check.gap_report(np.array([0.01, 0.05, 0.06, 0.2]), np.array([1, 0, 1, 0], bool))
    assert report["<0.04"] == {"robots": 1, "reached": 1.0}
    assert report["0.04-0.08"] == {"robots": 2, "reached": 0.5}
    assert report["0.08-0.12"] == {"robots": 0, "reached": None}
    assert report[">=0.12"] == {"robots": 1, "reached": 0.0}
    # The RND reward beside the env's: the fall's step stays out of the env reward's spread, the
    # steps after an episode out of both; near the gap and elsewhere split the acting steps.
    intrinsic = np.array([[0.1, 0.3], [0.3, 0.5], [9.0, 9.0]])
    env_reward = np.array([[1.0, 3.0], [-50.0, 1.0], [7.0, 7.0]])
    acting_steps = np.array([[1, 1], [1, 1], [0, 0]], bool)
    fell_now = np.array([[0, 0], [1, 0], [0, 0]], bool)
    near_first_gap = np.array([[0, 1], [1, 1], [1, 1]], bool)
    curiosity = gait_check.curiosity_report(intrinsic, env_reward, acting_steps, fell_now,
                                            near_first_gap, splits={"late": np.array(
                                                [[0, 0], [1, 0], [1, 1]], bool)})
    assert curiosity["intrinsic_per_step"]["mean"] == pytest.approx(0.3)
    assert curiosity["intrinsic_per_step"]["steps"] == 4
    extrinsic = curiosity["extrinsic_per_step_without_falls"]
    assert (extrinsic["mean"], extrinsic["steps"]) == (pytest.approx(5 / 3), 3)
    assert curiosity["std_ratio"] == pytest.approx(np.std([0.1, 0.3, 0.3, 0.5])
                                                   / np.std([1.0, 3.0, 1.0]))
    assert curiosity["intrinsic_near_first_gap"]["mean"] == pytest.approx(1.1 / 3)
    assert curiosity["intrinsic_elsewhere"] == {"mean": pytest.approx(0.1), "std": 0.0,
                                                "p90": pytest.approx(0.1), "steps": 1}
    assert curiosity["intrinsic_late"]["steps"] == 1  # acting steps only
    assert curiosity["intrinsic_late"]["mean"] == pytest.approx(0.3)
    # Arrival: robot 0 ends on its target; robot 1 passes through it and walks on; robot 2 dies
    # inside the radius: not reached, its distance taken at its last live step.
    xy = np.array([[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]],
                   [[0.9, 0.0], [1.0, 0.0], [1.0, 0.0]],
                   [[1.0, 0.0], [2.0, 0.0], [5.0, 0.0]]])
    live = np.array([[1, 1, 1], [1, 1, 1], [1, 1, 0]], bool)
    reached, within, arrival = gait_check.target_report(xy, live, np.array([[1.0, 0.0]] * 3), 0.5,
                                                        dt=0.5)
    np.testing.assert_array_equal(reached, [True, False, False])
    assert within.sum(axis=0).tolist() == [2, 1, 1]
    assert arrival["within_radius_at_some_step"] == 1.0
    assert arrival["final_distance_m"] == pytest.approx((0.0 + 1.0 + 0.0) / 3)
    assert arrival["first_within_s"] == pytest.approx(1.0)  # all three at their second step
    # After 1 s (the second step of 0.5 s): all three alive, 0.1, 0 and 0 m away.
    assert arrival["distance_by_second_m"] == pytest.approx([0.1 / 3])
    # Binned by the turn asked on arrival (each robot's second step): 5, 45 and 90 degrees; a
    # fourth robot that never gets there is counted apart.
    xy4 = np.concatenate([xy, np.full((3, 1, 2), 9.0)], axis=1)
    live4 = np.concatenate([live, np.ones((3, 1), bool)], axis=1)
    turn = np.radians(np.array([[10.0, -90.0, 170.0, 0.0], [5.0, -45.0, 90.0, 0.0],
                                [0.0, 0.0, 150.0, 0.0]]))
    by_turn = gait_check.turn_report(xy4, live4, np.array([[1.0, 0.0]] * 4), turn, 0.5, dt=0.5)
    assert by_turn.pop("never_within") == 1
    assert [b["robots"] for b in by_turn.values()] == [1, 0, 1, 1]
    assert by_turn["0-15 deg"]["reached"] == 1.0  # robot 0 stays
    assert by_turn["30-60 deg"]["reached"] == 0.0  # robot 1 walks on
    assert by_turn["60-180 deg"]["final_heading_error_rad"] == pytest.approx(np.radians(90.0))
    # A wider Gaussian: the std params times the scale, the rest unchanged; only with --sampled.
    wider = networks.scale_action_std(training.policy_params, 2.0)["params"]
    np.testing.assert_allclose(wider["std_param"]["value"],
                               2.0 * np.asarray(training.policy_params["params"]["std_param"]["value"]))
    np.testing.assert_array_equal(wider["Dense_0"]["kernel"],
                                  training.policy_params["params"]["Dense_0"]["kernel"])
    with pytest.raises(SystemExit):
        gait_check.main(["--ckpt", ckpt, "--std-scale", "2"])
    with pytest.raises(SystemExit):  # a mistyped override stops before any env is built
        gait_check.main(["--ckpt", ckpt, "--set", "sim.no_such_key=1"])


def test_an_exported_policy_acts_like_the_checkpoint_without_the_project(tiny_generalist, tmp_path):
    import numpy as np

    import evaluate
    import export
    from envs import anymal_d, navigation

    ckpt = str(tiny_generalist[0] / "checkpoints")
    out = tmp_path / "export"
    spec = export.main(["--ckpt", ckpt, "--out", str(out)])
    assert sorted(p.name for p in out.iterdir()) == sorted(export.FILES)
    _, policy = evaluate.load_policy(ckpt)
    size = spec["observation"]["size"]
    obs = np.random.default_rng(3).normal(scale=2.0, size=(7, size)).astype(np.float32)
    expected = np.asarray(policy(obs))
    assert expected.shape == (7, anymal_d.NUM_JOINTS) and np.abs(expected).max() > 1e-3
    np.testing.assert_allclose(export.numpy_policy(out)(obs), expected, rtol=1e-5, atol=1e-6)
    for batch in (obs[:1], obs):  # any batch size
        np.testing.assert_allclose(np.asarray(export.stablehlo_policy(out)(batch)),
                                   expected[:len(batch)], rtol=1e-5, atol=1e-6)
    # The spec is the env's interface: blocks back to back in the env's order, the robot's joints.
    layout = spec["observation"]["layout"]
    assert [(b["name"], b["size"]) for b in layout] == list(navigation.LAYOUT)
    assert [b["offset"] for b in layout] == list(np.cumsum([0] + [b["size"] for b in layout])[:-1])
    assert len(spec["observation"]["height_scan"]["points"]) == dict(navigation.LAYOUT)["height_scan"]
    assert spec["action"]["joint_names"] == list(anymal_d.JOINT_NAMES)
    assert spec["source"]["iteration"] == checkpoint.read_meta(ckpt)[0]
    assert spec["source"]["hidden_layers_trained_in"] == "float32"
    # An export is never overwritten, and a failed export leaves nothing behind.
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(FileExistsError, match="never overwritten"):
        export.main(["--ckpt", ckpt, "--out", str(out)])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    with pytest.raises(FileNotFoundError, match="no checkpoint directory"):
        export.main(["--ckpt", str(tmp_path / "missing"), "--out", str(tmp_path / "other")])
    assert not (tmp_path / "other").exists()


def test_training_curves_of_the_tiny_generalist(tiny_generalist, tmp_path):
    import plot_training

    generalist, _ = tiny_generalist
    records = plot_training.read_metrics(generalist)
    assert [r["iteration"] for r in records] == sorted({r["iteration"] for r in records})
    gzipped = tmp_path / "metrics.jsonl.gz"
    gzipped.write_bytes(gzip.compress((generalist / "metrics.jsonl").read_bytes()))
    assert plot_training.read_metrics(gzipped) == records
    out = plot_training.main(["--runs", str(generalist), str(generalist / "metrics.jsonl"),
                              "--labels", "a", "b", "--out", str(tmp_path / "curves.png")])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20000
    with pytest.raises(FileNotFoundError, match="no metrics file"):
        plot_training.read_metrics(tmp_path / "nothing")
    assert plot_training.run_label(generalist) == generalist.name
    assert plot_training.run_label(generalist / "metrics.jsonl") == generalist.name
    assert plot_training.run_label(pathlib.Path("results/bb_cpu_metrics.jsonl.gz")) == "bb_cpu"


def test_the_table_weights_episode_metrics_by_the_episodes_that_ended():
    import plot_training

    records = [{"iteration": 1, "episodes": 3.0, "episode/success": 1.0, "action_std": 0.4},
               {"iteration": 2, "episodes": 1.0, "episode/success": 0.0, "action_std": 0.2},
               {"iteration": 3, "episodes": 0.0, "episode/success": 0.0, "action_std": 0.3,
                "level/histogram": [0.75, 0.25], "level/episodes": [2.0, 1.0],
                "level/success": [0.5, 0.0]}]
    lines = plot_training.table(records, window=2).splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    first = dict(zip(header, (c.strip() for c in lines[2].strip("|").split("|"))))
    second = dict(zip(header, (c.strip() for c in lines[3].strip("|").split("|"))))
    assert first["iterations"] == "1-2" and first["success"] == "0.750"  # 3 of 4 episodes
    assert first["action std"] == "0.300" and first["above level 0"] == "-"
    assert second["iterations"] == "3-3" and second["success"] == "nan"  # no episode ended
    assert second["above level 0"] == "0.250"
    assert first["level-0 success"] == "-" and second["level-0 success"] == "0.500"


def test_window_stats_sum_over_the_episodes_not_the_iterations(tmp_path):
    import math

    window_stats = load_script("window_stats")

    def record(iteration, episodes, success, level_episodes, level_success):
        keys = {f"episode/{k}": 0.0 for k in window_stats.EPISODE_KEYS}
        levels = {f"level/{k}": [0.0, 0.0] for k in window_stats.LEVEL_KEYS}
        return {**keys, **levels, "iteration": iteration, "episodes": episodes,
                "episode/success": success, "level/episodes": level_episodes,
                "level/success": level_success, "level/histogram": [0.5, 0.5]}

    metrics = tmp_path / "metrics.jsonl"
    metrics.write_text("\n".join(json.dumps(r) for r in (
        record(1, 10.0, 1.0, [10.0, 0.0], [1.0, float("nan")]),  # before the window
        record(2, 3.0, 1.0, [1.0, 2.0], [1.0, 1.0]),
        record(3, 1.0, 0.0, [0.0, 1.0], [float("nan"), 0.0]))))
    rows = window_stats.window_rows(metrics, 2, 3)
    summary = window_stats.overall(rows)
    assert (summary["episodes"], summary["successes"]) == (4, 3)
    assert summary["success"] == pytest.approx(0.75)
    assert summary["success_se"] == pytest.approx(math.sqrt(0.75 * 0.25 / 4))
    levels = window_stats.per_level(rows)
    assert levels["episodes"] == [1, 3] and levels["success"] == [1.0, pytest.approx(0.667)]
    with pytest.raises(SystemExit, match="no iterations in 5-9"):
        window_stats.window_rows(metrics, 5, 9)
    with pytest.raises(SystemExit, match="no metrics file"):
        window_stats.window_rows(tmp_path / "missing", 2, 3)


def test_the_curiosity_noise_split_tells_the_states_spread_from_the_draws():
    import numpy as np

    curiosity_noise = load_script("curiosity_noise")
    rng = np.random.default_rng(0)
    per_state = rng.normal(0.1, 0.05, size=(30, 20))  # [T, B]
    draws = rng.choice([-0.01, 0.01], size=(400, 30, 20))  # std 0.01 around each state's mean
    mask = np.ones((30, 20), bool)
    mask[-5:] = False  # states after a fall do not count
    split = curiosity_noise.noise_split(per_state[None] + draws, mask)
    assert abs(split["mean"] - per_state[mask].mean()) < 1e-3
    assert abs(split["std_over_states_of_mean"] - per_state[mask].std()) < 1e-3
    assert abs(split["std_over_draws_mean"] - 0.01) < 1e-3


def test_rnd_predictor_lr_reads_hidden_sizes_and_keeps_its_held_out_seed_apart():
    import argparse

    rnd_predictor_lr = load_script("rnd_predictor_lr")
    assert rnd_predictor_lr.hidden_sizes("512x256") == (512, 256)
    for bad in ("512,512", "x", "0x128"):
        with pytest.raises(argparse.ArgumentTypeError, match="hidden sizes like 512x512"):
            rnd_predictor_lr.hidden_sizes(bad)
    seeds = rnd_predictor_lr.training_seeds(4)
    assert seeds[0] == 3 and len(set(seeds)) == 4 and 4 not in seeds  # 4 is the held-out set's


def test_the_compute_dtype_check_measures_action_and_value_differences_by_hand():
    import numpy as np

    compute_dtype_check = load_script("compute_dtype_check")
    std = np.full((4, 2), 0.5)
    mean = np.zeros((4, 2))
    value = np.array([0.0, 1.0, 2.0, 3.0])
    shifted = mean.copy()
    shifted[3, 0] = 0.1  # one action mean off by 0.2 std
    report = compute_dtype_check.distortion(((mean, std), value), ((shifted, std), value + 0.01))
    assert report["samples"] == 4
    assert report["mean_abs_diff_over_std"]["max"] == pytest.approx(0.2)
    assert report["mean_abs_diff_over_std"]["median"] == 0.0
    # Equal stds: the KL is the squared mean difference over twice the variance.
    assert report["kl"]["max"] == pytest.approx(0.1 ** 2 / (2 * 0.25))
    assert report["kl"]["mean"] == pytest.approx(0.1 ** 2 / (2 * 0.25) / 4)
    assert report["value_abs_diff"]["median"] == pytest.approx(0.01)
    assert report["value_std"] == pytest.approx(value.std())
