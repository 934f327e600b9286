"""PPO pieces against hand computations, RND, augmentation, checkpoints, and learning on a toy task."""

from __future__ import annotations

import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.training import distribution
from brax.training.acme import running_statistics

from agents import augment, checkpoint, losses, networks, ppo, rnd
from configs import common
from tests.toy_env import PointNavigation


def test_gae_matches_a_python_loop():
    rng = np.random.default_rng(0)
    T, B, gamma, lam = 6, 3, 0.9, 0.8
    rewards, values = rng.normal(size=(T, B)), rng.normal(size=(T, B))
    done = (rng.random((T, B)) < 0.3).astype(np.float32)
    bootstrap = rng.normal(size=B)
    returns, advantages = ppo.gae(jnp.asarray(rewards), jnp.asarray(values), jnp.asarray(done),
                                  jnp.asarray(bootstrap), gae_lambda=lam, discount=gamma)
    expected = np.zeros((T, B))
    for b in range(B):
        gae = 0.0
        for t in reversed(range(T)):
            next_value = bootstrap[b] if t == T - 1 else values[t + 1, b]
            delta = rewards[t, b] + gamma * (1 - done[t, b]) * next_value - values[t, b]
            gae = delta + gamma * lam * (1 - done[t, b]) * gae
            expected[t, b] = gae
    np.testing.assert_allclose(np.asarray(advantages), expected, atol=1e-5)
    np.testing.assert_allclose(np.asarray(returns), expected + values, atol=1e-5)


def test_advantage_spread_marks_the_steps_a_fall_reaches():
    # discount * lambda = 0.4: 0.4^2 >= 0.1 > 0.4^3, so a fall reaches itself and 2 steps back.
    # Robot 0 falls at step 4; robot 1's episode times out at step 1 (not a fall), then falls at
    # step 2 of the next one, which began at step 2.
    done = np.array([[0, 0], [0, 1], [0, 1], [0, 0], [1, 0], [0, 0]], np.float32)
    fell = np.array([[0, 0], [0, 0], [0, 1], [0, 0], [1, 0], [0, 0]], np.float32)
    advantage = np.array([[1, 1], [1, 1], [2, 4], [2, 1], [2, 1], [1, 1]], np.float32)
    out = ppo.advantage_spread(jnp.asarray(advantage), jnp.asarray(done), jnp.asarray(fell),
                               discount=0.8, gae_lambda=0.5)
    before_fall = np.array([[0, 0], [0, 0], [1, 1], [1, 0], [1, 0], [0, 0]], bool)
    assert float(out["advantage/before_fall_steps"]) == pytest.approx(before_fall.mean())
    assert float(out["advantage/before_fall_square_share"]) == pytest.approx(
        (advantage[before_fall] ** 2).sum() / (advantage ** 2).sum())
    assert float(out["advantage/std"]) == pytest.approx(advantage.std(), rel=1e-5)


def test_ppo_loss_matches_hand_computation():
    """A fixed Gaussian policy N(loc, scale) and value function, and two samples."""
    loc, scale, value = jnp.array([[0.2], [-0.1]]), jnp.array([[0.5], [0.5]]), jnp.array([1.0, 3.0])
    nets = types.SimpleNamespace(
        parametric_action_distribution=distribution.NormalDistribution(1),
        policy_network=types.SimpleNamespace(apply=lambda n, p, o: (loc, scale)),
        value_network=types.SimpleNamespace(apply=lambda n, p, o: value))
    action = np.array([[0.4], [0.0]])
    log_prob = -0.5 * ((action[:, 0] - loc[:, 0]) / 0.5) ** 2 - np.log(0.5) - 0.5 * np.log(2 * np.pi)
    old_log_prob = log_prob - np.array([0.5, -0.05])  # ratios e^0.5 = 1.65 (clipped) and e^-0.05
    batch = dict(obs=jnp.zeros((2, 1)), action=jnp.asarray(action),
                 old_log_prob=jnp.asarray(old_log_prob), advantage=jnp.array([1.0, -2.0]),
                 target_value=jnp.array([1.5, 2.0]), old_value=jnp.array([1.1, 2.5]))
    total, parts = losses.ppo_loss(None, None, None, batch, jax.random.PRNGKey(0), nets,
                                   clip_epsilon=0.2, value_clip=True, value_loss_coef=1.0,
                                   entropy_coef=0.01)
    ratio = np.exp([0.5, -0.05])
    surrogate = np.minimum(ratio * [1.0, -2.0], np.clip(ratio, 0.8, 1.2) * [1.0, -2.0])
    # value 1.0 vs old 1.1 (inside the clip) and 3.0 vs old 2.5 (clipped to 2.7)
    value_loss = np.mean([max(0.25, 0.25), max(1.0, 0.49)])
    entropy = 0.5 * np.log(2 * np.pi * np.e * 0.25)
    assert float(parts["policy_loss"]) == pytest.approx(-surrogate.mean(), rel=1e-5)
    assert float(parts["value_loss"]) == pytest.approx(value_loss, rel=1e-5)
    assert float(parts["entropy"]) == pytest.approx(entropy, rel=1e-4)
    assert float(total) == pytest.approx(-surrogate.mean() + value_loss - 0.01 * entropy, rel=1e-5)


def test_augmentation_is_4x_and_repeats_the_targets():
    env = PointNavigation()
    rng = np.random.default_rng(1)
    batch = {k: jnp.asarray(rng.normal(size=(5, 2)) if k in ("obs", "action") else rng.normal(size=5))
             for k in ("obs", "action", "advantage", "target_value", "old_log_prob")}
    out = augment.augment(batch, env.mirror_observation, env.mirror_action)
    assert all(v.shape[0] == 20 for v in out.values())
    for k in ("advantage", "target_value", "old_log_prob"):
        np.testing.assert_array_equal(out[k], np.tile(np.asarray(batch[k]), 4))
    for i, kind in enumerate(augment.MIRRORS, start=1):
        mirrored = out["obs"][5 * i:5 * (i + 1)]
        np.testing.assert_allclose(env.mirror_observation(mirrored, kind), batch["obs"])
    np.testing.assert_allclose(out["obs"][:5], batch["obs"])

    # The RND predictor learns the visited pairs only: its loss on the augmented batch is its loss
    # on the originals, whatever the mirrored copies hold.
    trainer = ppo.Trainer(env, _toy_config())
    state = trainer.init(jax.random.PRNGKey(0))
    params = (state.policy_params, state.value_params, state.rnd_predictor_params)
    out["old_value"] = out["target_value"]
    _, parts = trainer._loss(params, state, out, jax.random.PRNGKey(1), 5)
    scrambled = dict(out, obs=out["obs"].at[5:].set(9.0), action=out["action"].at[5:].set(-9.0))
    _, parts_scrambled = trainer._loss(params, state, scrambled, jax.random.PRNGKey(1), 5)
    expected = trainer.rnd.loss(state.rnd_predictor_params, state.rnd_target_params,
                                state.normalizer, batch["obs"], batch["action"])
    np.testing.assert_allclose(parts["rnd_loss"], expected, rtol=1e-6)
    np.testing.assert_allclose(parts_scrambled["rnd_loss"], expected, rtol=1e-6)


def test_rnd_reward_falls_for_trained_inputs_and_stays_for_novel_ones():
    import optax
    from brax.training.acme import running_statistics

    net = rnd.RND(4, 2, (32, 32), (64, 64), 8)
    predictor, target = net.init(jax.random.PRNGKey(0))
    normalizer = running_statistics.init_state(jax.ShapeDtypeStruct((4,), jnp.float32))
    rng = np.random.default_rng(2)
    seen_obs, seen_act = jnp.asarray(rng.normal(size=(64, 4))), jnp.asarray(rng.normal(size=(64, 2)))
    novel_obs, novel_act = seen_obs + 4.0, seen_act - 3.0
    optimizer = optax.adam(3e-3)
    opt_state = optimizer.init(predictor)

    @jax.jit
    def train(predictor, opt_state):
        grads = jax.grad(net.loss)(predictor, target, normalizer, seen_obs, seen_act)
        updates, opt_state = optimizer.update(grads, opt_state)
        return optax.apply_updates(predictor, updates), opt_state

    before_seen = float(net.error(predictor, target, normalizer, seen_obs, seen_act).mean())
    for _ in range(300):
        predictor, opt_state = train(predictor, opt_state)
    after_seen = float(net.error(predictor, target, normalizer, seen_obs, seen_act).mean())
    after_novel = float(net.error(predictor, target, normalizer, novel_obs, novel_act).mean())
    assert after_seen < 0.2 * before_seen
    assert after_novel > 5 * after_seen


def _toy_config(**ppo_overrides):
    config = common.base_config("navigation")
    config.ppo.update(dict(dict(num_envs=64, unroll_length=20, num_epochs=4, num_minibatches=4,
                                policy_hidden_sizes=(32, 32), value_hidden_sizes=(32, 32),
                                learning_rate=3e-3, entropy_coef=0.0), **ppo_overrides))
    config.rnd.update(predictor_hidden_sizes=(16,), target_hidden_sizes=(16,), output_size=4)
    return config


@pytest.mark.parametrize("compute_dtype", ["float32", "bfloat16"])
def test_ppo_with_rnd_and_augmentation_learns_the_toy_task(compute_dtype):
    env = PointNavigation()
    trainer = ppo.Trainer(env, _toy_config(compute_dtype=compute_dtype))
    state = trainer.init(jax.random.PRNGKey(0))
    env_state = trainer.reset_envs(jax.random.PRNGKey(1))
    returns = []
    for i in range(40):
        state, env_state, metrics = trainer.iteration(state, env_state, jax.random.PRNGKey(10 + i))
        returns.append(float(metrics["episode/return"]))
    assert np.all(np.isfinite(returns))
    first, last = np.mean(returns[:3]), np.mean(returns[-3:])
    # An episode's best return is the initial distance (0.77 on average); random actions get ~0.
    assert last > first + 0.3 and last > 0.45, (first, last)


def test_checkpoint_round_trip_gives_identical_params_and_actions(tmp_path):
    env = PointNavigation()
    config = _toy_config()
    trainer = ppo.Trainer(env, config)
    state = trainer.init(jax.random.PRNGKey(3))
    env_state = trainer.reset_envs(jax.random.PRNGKey(4))
    state, env_state, _ = trainer.iteration(state, env_state, jax.random.PRNGKey(5))
    meta = checkpoint.meta_of(config, env.observation_size, env.action_size)
    mngr = checkpoint.manager(tmp_path)
    checkpoint.save(mngr, 1, {"training": state}, meta, wait=True)
    fresh = trainer.init(jax.random.PRNGKey(99))
    step, restored, restored_meta = checkpoint.restore(tmp_path, {"training": fresh})
    restored = restored["training"]
    assert step == 1 and restored_meta["observation_size"] == 2
    for a, b in zip(jax.tree_util.tree_leaves(state), jax.tree_util.tree_leaves(restored)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    obs = jnp.asarray(np.random.default_rng(0).normal(size=(7, 2)), jnp.float32)
    np.testing.assert_array_equal(trainer.policy(state)(obs, None),
                                  trainer.policy(restored)(obs, None))
    other = dict(meta, observation_size=3, policy_hidden_sizes=[64])
    with pytest.raises(ValueError, match="observation_size: checkpoint has 2, config needs 3"):
        checkpoint.check_compatible(meta, other, "x")
    older = {k: v for k, v in meta.items() if k != "format"}  # written before formats were named
    with pytest.raises(ValueError, match="training-state format 1, this code reads format 2"):
        checkpoint.check_compatible(older, meta, "x")
    with pytest.raises(FileNotFoundError, match="no checkpoint directory"):
        checkpoint.read_meta(tmp_path / "missing")


def test_the_same_seed_gives_the_same_run():
    env = PointNavigation()
    trainer = ppo.Trainer(env, _toy_config())

    def run(seed):
        state = trainer.init(jax.random.PRNGKey(seed))
        env_state = trainer.reset_envs(jax.random.PRNGKey(seed + 1))
        for i in range(2):
            state, env_state, _ = trainer.iteration(state, env_state, jax.random.PRNGKey(seed + i))
        return jax.tree_util.tree_leaves(state.policy_params)

    for a, b in zip(run(0), run(0)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert not all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(run(0), run(5)))


def test_iterations_compile_once_and_the_loss_sees_the_policy_that_acted():
    env = PointNavigation()
    config = _toy_config(schedule="fixed", learning_rate=0.0)
    config.augment.enabled = False  # mirrored samples' ratios differ from 1 by design
    trainer = ppo.Trainer(env, config)
    state = trainer.place(trainer.init(jax.random.PRNGKey(0)))
    env_state = trainer.reset_envs(jax.random.PRNGKey(1))
    for i in range(3):
        state, env_state, metrics = trainer.iteration(state, env_state, jax.random.PRNGKey(2 + i))
        # No step is taken, so the policy in the loss is the one that acted: ratio 1, KL 0 (the
        # normalizer takes the rollout in only after the epochs).
        assert float(metrics["loss/kl"]) < 1e-6, i
        assert float(metrics["loss/clip_fraction"]) == 0.0, i
    assert trainer.compilations == 1  # the state comes back with the types it went in


def test_bad_trainer_settings_name_the_key():
    env = PointNavigation()
    with pytest.raises(ValueError, match="ppo.matmul_precision must be one of"):
        ppo.Trainer(env, _toy_config(matmul_precision="fp8"))
    with pytest.raises(ValueError, match="ppo.schedule must be"):
        ppo.Trainer(env, _toy_config(schedule="cosine"))
    with pytest.raises(ValueError, match="ppo.compute_dtype must be one of"):
        ppo.Trainer(env, _toy_config(compute_dtype="float16"))


def test_auto_compute_dtype_is_float32_on_the_cpu_and_bfloat16_on_accelerators():
    assert networks.resolve_compute_dtype("auto") == "float32"  # the suite runs on the CPU
    assert networks.resolve_compute_dtype("auto", backend="cpu") == "float32"
    assert networks.resolve_compute_dtype("auto", backend="gpu") == "bfloat16"
    assert networks.resolve_compute_dtype("auto", backend="tpu") == "bfloat16"
    assert networks.resolve_compute_dtype("bfloat16", backend="cpu") == "bfloat16"
    with pytest.raises(ValueError, match=r"ppo.compute_dtype must be one of .*'auto'.*'fp16'"):
        networks.resolve_compute_dtype("fp16")


def test_bfloat16_hidden_layers_give_float32_outputs_and_gradients_near_float32s():
    """The same params through the float32 and the bfloat16 networks: float32 outputs that agree
    to bfloat16's precision, and float32 gradients for every param that point the same way."""
    config = ppo.default_config().ppo
    obs_size, action_size = 30, 12
    exact = networks.make_ppo_networks(obs_size, action_size, config)
    config.compute_dtype = "bfloat16"
    fast = networks.make_ppo_networks(obs_size, action_size, config)
    policy = networks.scale_mean_layer(exact.policy_network.init(jax.random.PRNGKey(0)), 0.5)
    value = exact.value_network.init(jax.random.PRNGKey(1))
    normalizer = running_statistics.init_state(jax.ShapeDtypeStruct((obs_size,), jnp.float32))
    obs = jax.random.normal(jax.random.PRNGKey(2), (64, obs_size))

    def flat(outputs):  # the actor gives (mean, std), the critic the value
        leaves = jax.tree_util.tree_leaves(outputs)
        assert all(leaf.dtype == jnp.float32 for leaf in leaves)
        return jnp.concatenate([leaf.ravel() for leaf in leaves])

    for nets_exact, nets_fast, params in ((exact.policy_network, fast.policy_network, policy),
                                          (exact.value_network, fast.value_network, value)):
        out_exact = flat(nets_exact.apply(normalizer, params, obs))
        out_fast = flat(nets_fast.apply(normalizer, params, obs))
        scale = float(jnp.abs(out_exact).max())
        np.testing.assert_allclose(out_fast, out_exact, atol=0.03 * scale)
        assert not np.allclose(out_fast, out_exact, atol=1e-6)  # bfloat16 really ran

        def loss(p, net):
            return jnp.sum(jnp.sin(flat(net.apply(normalizer, p, obs))))

        grads_exact = jax.grad(loss)(params, nets_exact)
        grads_fast = jax.grad(loss)(params, nets_fast)
        for g_exact, g_fast in zip(jax.tree_util.tree_leaves(grads_exact),
                                   jax.tree_util.tree_leaves(grads_fast)):
            assert g_fast.dtype == jnp.float32
            cosine = jnp.vdot(g_exact, g_fast) / (jnp.linalg.norm(g_exact) *
                                                  jnp.linalg.norm(g_fast))
            assert float(cosine) > 0.99


@pytest.mark.parametrize("output_scale, symmetric", [(0.01, True), (1.0, False)])
def test_the_initial_policy_is_symmetric_so_mirrored_samples_start_unclipped(
        flat_env, output_scale, symmetric):
    """Mirrored copies keep the original's behaviour log-probability; they are inside the clip
    range only if the policy is (near) symmetric, as the default's small mean layer makes it.
    At Brax's init scale (1.0) most of them were clipped at the first iteration."""
    config = common.base_config("navigation")
    config.ppo.policy_output_scale = output_scale
    trainer = ppo.Trainer(flat_env, config)
    state = trainer.init(jax.random.PRNGKey(0))
    obs = jax.vmap(flat_env.reset)(jax.random.split(jax.random.PRNGKey(1), 64)).obs
    obs = obs + jax.random.normal(jax.random.PRNGKey(2), obs.shape)  # states off the spawn pose
    dist = trainer.networks.parametric_action_distribution
    logits = trainer.networks.policy_network.apply(state.normalizer, state.policy_params, obs)
    action = dist.sample_no_postprocessing(logits, jax.random.PRNGKey(3))
    log_prob = dist.log_prob(logits, action)
    for kind in augment.MIRRORS:
        mirrored = trainer.networks.policy_network.apply(
            state.normalizer, state.policy_params, flat_env.mirror_observation(obs, kind))
        ratio = jnp.exp(dist.log_prob(mirrored, flat_env.mirror_action(action, kind)) - log_prob)
        clipped = float(jnp.mean(jnp.abs(ratio - 1) > config.ppo.clip_epsilon))
        # At the default std 0.5 one of these 64 perturbed states leaves it (left-right); on the
        # H200 the first iteration clipped as many mirrored samples as originals (ab1_h200.md).
        assert (clipped < 0.05) if symmetric else (clipped > 0.5), (kind, clipped)
