"""PPO with RND curiosity and symmetry-augmented minibatches; one jitted function per iteration.

An iteration (`Trainer.iteration`, jitted whole):
  1. roll the batched env out for `unroll_length` steps with the current policy (`jax.lax.scan`);
  2. add the intrinsic reward `rnd.reward_weight * RND error(s, a)` to each step's env reward;
  3. values of every step and of the last observation; GAE advantages and returns (Brax's
     `compute_gae`; a finite-horizon time-out is terminal, the observation holds the time left);
  4. `num_epochs` passes over the rollout in `num_minibatches` shuffled minibatches (`jax.lax.scan`),
     each augmented 4x by the env's mirrors, one Adam step on PPO loss + `rnd.loss_weight` x RND
     predictor loss (on the original samples only); the learning rate adapts to the policy's KL
     (rsl_rl's rule) or stays fixed;
  5. update the observation normalizer (Brax's running statistics) with the rollout, after the
     epochs, so the loss sees the policy that acted.

The trainer knows nothing about robots: it uses `env.reset/step`, `env.mirror_observation/action`
and the observation and action sizes.

Devices: the trainer runs on a 1-D mesh (`agents/parallel.py`), by default the first device; the
envs are split over the mesh and the parameters replicated, and the result does not depend on the
number of devices.
"""

from __future__ import annotations

import math
from typing import Any

import flax
import jax
import jax.numpy as jnp
import optax
from brax.training.acme import running_statistics
from brax.training.agents.ppo import losses as brax_losses
from ml_collections import config_dict

from agents import augment, losses, networks, parallel, rnd

EPISODE_METRICS_PREFIX = "sum/"
EPISODE_METRICS = ("success", "arrived", "distance", "distance_ratio", "episode_time", "fell",
                   "blowup")
MATMUL_PRECISIONS = ("default", "tensorfloat32", "bfloat16", "float32")


def default_config() -> config_dict.ConfigDict:
    """The paper's learning settings (Table III) and rsl_rl's PPO defaults where the paper is silent."""
    return config_dict.ConfigDict(dict(
        ppo=dict(num_envs=4096, unroll_length=48, num_epochs=5, num_minibatches=4,
                 learning_rate=1e-3, schedule="adaptive", desired_kl=0.01, clip_epsilon=0.2,
                 # No value clipping (rsl_rl clips): a fall is charged its whole weight at once
                 # (envs/rewards.py), and a critic that may move only clip_epsilon per iteration
                 # lags by hundreds of iterations (results/value_clip_cpu.md).
                 value_clip=False, value_loss_coef=1.0, entropy_coef=0.005, discount=0.99,
                 gae_lambda=0.95, max_grad_norm=1.0, normalize_advantage=True,
                 policy_hidden_sizes=(512, 256, 128), value_hidden_sizes=(512, 256, 128),
                 activation="elu",
                 # legged_gym's and Isaac Lab's 1.0 survived with less progress than 0.5, charged
                 # 1.5 x its contact-force and joint-velocity-limit penalties (-19.5 vs -12.8 per
                 # episode at iteration ~90, results/ab1_h200.md).
                 init_noise_std=0.5,
                 # The actor's mean layer starts this much smaller than Brax's init (CleanRL's
                 # 0.01): a near-zero mean is a symmetric policy, so mirrored samples start inside
                 # the clip range. At Brax's scale their log-ratios reached +-6..11 at the first
                 # iteration, 95 % were clipped and the unbounded terms swamped the gradient
                 # (episodes 0.47 s vs 1.02 s without augmentation after 12 CPU iterations).
                 policy_output_scale=0.01,
                 # Precision of the learning step's float32 matmuls (networks, RND); the physics
                 # keeps its own. On GPUs JAX's "default" and "bfloat16" are both TF32: an H100
                 # ran the learning step in 0.237 s with either (results/
                 # bench_learn_precision_h100.json). bfloat16 arithmetic is `compute_dtype`.
                 matmul_precision="default",
                 # "bfloat16": the actor's and critic's hidden layers, in the rollout and the
                 # learning step, run in bfloat16; output layers, params and optimizer stay
                 # float32. "auto": bfloat16 on a GPU, float32 on the CPU (agents/networks.py).
                 compute_dtype="auto"),
        rnd=dict(enabled=True, predictor_hidden_sizes=(128, 128), target_hidden_sizes=(256, 256),
                 output_size=16, reward_weight=1.0, loss_weight=1.0,
                 # False: no curiosity for the rest of an episode once the env's "arrived"
                 # metric is set (within the success radius at some step). On flat ground,
                 # curiosity paid after arrival competes with holding the target: from 3603 an arm
                 # at 1.0 relearnt the hold to 44.5 % of 2 m targets, one at 0 to 66.0 %
                 # (results/homing_cpu.md). Sticky, so that leaving the target does not pay. On
                 # the stones it did not bring the hold back, at 256 robots or 2048, but it cut the
                 # falls: the generalist sets False (configs/se.py, results/hold_ab_h200.md); the
                 # default stays the paper's.
                 pays_after_arrival=True),
        augment=dict(enabled=True, mirrors=augment.MIRRORS),
    ))


@flax.struct.dataclass
class TrainingState:
    """Everything an iteration updates; saved whole in checkpoints."""

    policy_params: Any
    value_params: Any
    rnd_predictor_params: Any
    rnd_target_params: Any
    normalizer: running_statistics.RunningStatisticsState
    optimizer_state: Any
    learning_rate: jax.Array
    iteration: jax.Array  # env-steps are counted on the host (runner), saved in checkpoint meta


def gae(rewards, values, done, bootstrap_value, *, gae_lambda: float, discount: float):
    """(lambda-returns, GAE advantages), both [T, B], from [T, B] rewards, values and done flags.

    Brax's `compute_gae` gives the lambda-returns; its second output is a TD-style advantage
    (r + gamma v_{t+1} - V_t), so the GAE advantage is taken as lambda-return minus value, as
    rsl_rl's PPO does. Episodes that end (`done`) are not bootstrapped.
    """
    returns, _ = brax_losses.compute_gae(
        truncation=jnp.zeros_like(rewards), termination=done, rewards=rewards, values=values,
        bootstrap_value=bootstrap_value, lambda_=gae_lambda, discount=discount)
    return returns, returns - values


def advantage_spread(advantage, done, fell, *, discount: float, gae_lambda: float) -> dict:
    """How much of the advantages' spread the falls make, from [T, B] advantages (before their
    normalization), done and fell flags: the share of the steps a fall's GAE reaches with weight
    >= 10 % ((discount * gae_lambda)^k >= 0.1, k steps before it in the same episode and rollout)
    and their share of the summed squared advantage, beside the advantages' std.

    Normalized by one std over the whole batch, the per-step task signal is small wherever rare,
    large fall penalties set that std."""
    reach = int(math.log(0.1) / math.log(discount * gae_lambda))

    def steps_to_fall(following, step):  # backwards in time
        fell_now, done_now = step
        here = jnp.where(fell_now > 0, 0, jnp.where(done_now > 0, reach + 1, following + 1))
        return here, here

    _, until = jax.lax.scan(steps_to_fall, jnp.full(done.shape[1:], reach + 1, jnp.int32),
                            (fell, done), reverse=True)
    before_fall = (until <= reach).astype(jnp.float32)
    squared = advantage ** 2
    return {"advantage/std": jnp.std(advantage),
            "advantage/before_fall_steps": jnp.mean(before_fall),
            "advantage/before_fall_square_share": (jnp.sum(squared * before_fall)
                                                   / jnp.maximum(jnp.sum(squared), 1e-12))}


def _strongly_typed(tree):
    return jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype=jnp.result_type(x)), tree)


class Trainer:
    """Builds the networks, the optimizer and the jitted iteration for one env and config."""

    def __init__(self, env, config: config_dict.ConfigDict, mesh: jax.sharding.Mesh | None = None):
        self.env = env
        self.config = config
        self.mesh = parallel.make_mesh(1) if mesh is None else mesh
        p = config.ppo
        if p.schedule not in ("adaptive", "fixed"):
            raise ValueError(f"ppo.schedule must be 'adaptive' or 'fixed', got {p.schedule!r}")
        batch = self.steps_per_iteration
        if batch % p.num_minibatches:
            raise ValueError(f"num_envs * unroll_length = {batch} is not divisible by "
                             f"num_minibatches = {p.num_minibatches}")
        devices = self.mesh.size
        if p.num_envs % devices or (batch // p.num_minibatches) % devices:
            raise ValueError(f"ppo.num_envs = {p.num_envs} (and each minibatch) must split evenly "
                             f"over {devices} devices")
        if p.matmul_precision not in MATMUL_PRECISIONS:
            raise ValueError(f"ppo.matmul_precision must be one of {MATMUL_PRECISIONS}, got "
                             f"{p.matmul_precision!r}")
        unknown = set(config.augment.mirrors) - set(augment.MIRRORS)
        if unknown:
            raise ValueError(f"unknown mirrors {sorted(unknown)}; expected some of {augment.MIRRORS}")
        self.networks = networks.make_ppo_networks(env.observation_size, env.action_size, p)
        self.rnd = rnd.RND(env.observation_size, env.action_size, config.rnd.predictor_hidden_sizes,
                           config.rnd.target_hidden_sizes, config.rnd.output_size)
        self.optimizer = optax.chain(
            optax.clip_by_global_norm(p.max_grad_norm),
            optax.inject_hyperparams(optax.adam)(learning_rate=p.learning_rate))
        self._step = jax.vmap(env.step)
        self._replicated = parallel.replicated(self.mesh)
        self._split_envs = parallel.split_envs(self.mesh)
        self.iteration = jax.jit(
            self._iteration, in_shardings=(self._replicated, self._split_envs, self._replicated),
            out_shardings=(self._replicated, self._split_envs, self._replicated))

    # --- state --------------------------------------------------------------------------------
    def init(self, rng: jax.Array) -> TrainingState:
        policy_key, value_key, rnd_key = jax.random.split(rng, 3)
        # Strongly typed array leaves: a weakly typed one (Brax's std init) or a Python float
        # (the normalizer's `std_eps`) comes back from the first iteration as another type, and
        # the second iteration compiled again (30 s on the H100).
        policy = networks.scale_mean_layer(self.networks.policy_network.init(policy_key),
                                           self.config.ppo.policy_output_scale)
        policy = _strongly_typed(policy)
        value = _strongly_typed(self.networks.value_network.init(value_key))
        predictor, target = self.rnd.init(rnd_key)
        normalizer = _strongly_typed(running_statistics.init_state(
            jax.ShapeDtypeStruct((self.env.observation_size,), jnp.float32)))
        return TrainingState(
            policy_params=policy, value_params=value, rnd_predictor_params=predictor,
            rnd_target_params=target, normalizer=normalizer,
            optimizer_state=self.optimizer.init((policy, value, predictor)),
            learning_rate=jnp.asarray(self.config.ppo.learning_rate, jnp.float32),
            iteration=jnp.zeros((), jnp.int32))

    @property
    def steps_per_iteration(self) -> int:
        """Env-steps one iteration collects (all devices). Counted on the host as a Python int:
        an int32 counter in the state would overflow past 2.1 B (8000 iterations at 8192 envs)."""
        return self.config.ppo.num_envs * self.config.ppo.unroll_length

    @property
    def compilations(self) -> int:
        """How many versions of the iteration have been compiled (1 once it has run: more means
        some state leaf came back with another type or sharding)."""
        return self.iteration._cache_size()

    def place(self, state: TrainingState) -> TrainingState:
        """The training state replicated on the trainer's devices."""
        return parallel.place(state, self._replicated)

    def map_envs(self, fn, *per_env):
        """`fn` applied to each env's slice of `per_env` (leading axis: envs), the envs split over
        the trainer's devices; e.g. `map_envs(env.reset, keys)` -> batched env state."""
        mapped = jax.shard_map(jax.vmap(fn), mesh=self.mesh,
                               in_specs=(parallel.ENVS,) * len(per_env), out_specs=parallel.ENVS,
                               check_vma=False)
        return jax.jit(mapped, out_shardings=self._split_envs)(
            *parallel.place(per_env, self._split_envs))

    def reset_envs(self, rng: jax.Array):
        return self.map_envs(self.env.reset, jax.random.split(rng, self.config.ppo.num_envs))

    # --- acting -------------------------------------------------------------------------------
    def act(self, actor, obs, rng=None, deterministic: bool = True):
        """Action [..., A] for obs [..., O] of `actor` = (normalizer, policy params): the
        Gaussian's mean when deterministic, else a sample (needs rng). The actor is an argument,
        so one compiled function serves every checkpoint of these networks' sizes."""
        normalizer, policy_params = actor
        logits = self.networks.policy_network.apply(normalizer, policy_params, obs)
        dist = self.networks.parametric_action_distribution
        return dist.mode(logits) if deterministic else dist.sample(logits, rng)

    def policy(self, state: TrainingState, deterministic: bool = True):
        """obs [..., O], rng -> action [..., A] (the Gaussian's mean when deterministic)."""
        actor = (state.normalizer, state.policy_params)
        return lambda obs, rng: self.act(actor, obs, rng, deterministic)

    def _rollout(self, state: TrainingState, env_state, rng):
        """(last env state, records [T, B, ...]) of `unroll_length` steps; each device steps its
        own envs (`jax.shard_map`), with no communication between devices."""
        dist = self.networks.parametric_action_distribution
        num_envs, action_size = self.config.ppo.num_envs, self.env.action_size

        def on_device(state, env_state, keys):
            info = dict(env_state.info)
            info["iteration"] = jnp.full_like(info["iteration"], state.iteration)
            env_state = env_state.replace(info=info)
            local_envs = env_state.obs.shape[0]
            first = jax.lax.axis_index(parallel.AXIS) * local_envs

            def one_step(env_state, key):
                logits = self.networks.policy_network.apply(state.normalizer, state.policy_params,
                                                            env_state.obs)
                # Noise for every env, of which this device takes its slice: the actions do not
                # depend on how the envs are split (the Gaussian sample of Brax's distribution).
                noise = jax.lax.dynamic_slice_in_dim(
                    jax.random.normal(key, (num_envs, action_size)), first, local_envs)
                action = logits[0] + logits[1] * noise
                next_state = self._step(env_state, dist.postprocess(action))
                record = dict(obs=env_state.obs, action=action,
                              old_log_prob=dist.log_prob(logits, action), old_loc=logits[0],
                              old_scale=logits[1], reward=next_state.reward, done=next_state.done,
                              metrics=next_state.metrics)
                return next_state, record

            return jax.lax.scan(one_step, env_state, keys)

        keys = jax.random.split(rng, self.config.ppo.unroll_length)
        return jax.shard_map(
            on_device, mesh=self.mesh, in_specs=(parallel.REPLICATED, parallel.ENVS,
                                                 parallel.REPLICATED),
            out_specs=(parallel.ENVS, parallel.ENVS_AFTER_TIME), check_vma=False,
        )(state, env_state, keys)

    # --- learning -----------------------------------------------------------------------------
    def _loss(self, params, state, batch, rng, num_original=None):
        policy, value, predictor = params
        p = self.config.ppo
        total, parts = losses.ppo_loss(
            policy, value, state.normalizer, batch, rng, self.networks,
            clip_epsilon=p.clip_epsilon, value_clip=p.value_clip,
            value_loss_coef=p.value_loss_coef, entropy_coef=p.entropy_coef,
            num_original=num_original)
        if self.config.rnd.enabled:
            # The predictor learns the visited pairs only, not their mirrors (rsl_rl does the
            # same): novelty is a property of what was visited, and this is a quarter of the work.
            rnd_loss = self.rnd.loss(predictor, state.rnd_target_params, state.normalizer,
                                     batch["obs"][:num_original], batch["action"][:num_original])
            total = total + self.config.rnd.loss_weight * rnd_loss
            parts["rnd_loss"] = rnd_loss
        return total, parts

    def _minibatch_step(self, state: TrainingState, minibatch, rng):
        p = self.config.ppo
        if self.config.augment.enabled:
            fields = {k: minibatch[k] for k in ("obs", "action", "old_log_prob", "advantage",
                                                "target_value", "old_value")}
            batch = augment.augment(fields, self.env.mirror_observation, self.env.mirror_action,
                                    tuple(self.config.augment.mirrors))
            num_original = minibatch["obs"].shape[0]
        else:
            batch, num_original = minibatch, None
        params = (state.policy_params, state.value_params, state.rnd_predictor_params)
        (_, parts), grads = jax.value_and_grad(self._loss, has_aux=True)(
            params, state, batch, rng, num_original)
        clip_state, adam_state = state.optimizer_state
        adam_state = adam_state._replace(
            hyperparams=dict(adam_state.hyperparams, learning_rate=state.learning_rate))
        optimizer_state = (clip_state, adam_state)
        updates, optimizer_state = self.optimizer.update(grads, optimizer_state, params)
        policy, value, predictor = optax.apply_updates(params, updates)

        logits = self.networks.policy_network.apply(state.normalizer, policy, minibatch["obs"])
        kl = jnp.mean(losses.gaussian_kl(minibatch["old_loc"], minibatch["old_scale"], *logits))
        learning_rate = state.learning_rate
        if p.schedule == "adaptive":
            learning_rate = jnp.where(kl > 2 * p.desired_kl, learning_rate / 1.5, learning_rate)
            learning_rate = jnp.where(kl < p.desired_kl / 2, learning_rate * 1.5, learning_rate)
            learning_rate = jnp.clip(learning_rate, 1e-5, 1e-2)
        parts["kl"] = kl
        return state.replace(policy_params=policy, value_params=value,
                             rnd_predictor_params=predictor, optimizer_state=optimizer_state,
                             learning_rate=learning_rate), parts

    def _iteration(self, state: TrainingState, env_state, rng):
        rollout_key, learn_key = jax.random.split(rng)
        env_state, data = self._rollout(state, env_state, rollout_key)
        state, parts, intrinsic, advantage = self.learn(state, data, env_state.obs, learn_key)
        metrics = {f"loss/{k}": jnp.mean(v) for k, v in parts.items()}
        metrics.update(self._rollout_metrics(data, intrinsic))
        if "fell" in data["metrics"]:
            metrics.update(advantage_spread(advantage, data["done"], data["metrics"]["fell"],
                                            discount=self.config.ppo.discount,
                                            gae_lambda=self.config.ppo.gae_lambda))
        metrics["learning_rate"] = state.learning_rate
        metrics["action_std"] = jnp.mean(data["old_scale"])
        return state, env_state, metrics

    def learn(self, state: TrainingState, data, last_obs, rng):
        """Steps 2-5 of an iteration on a rollout: (state, loss parts [epochs, minibatches],
        intrinsic reward [T, B], GAE advantages [T, B] before their normalization).

        `data`: the rollout's records ("obs" [T, B, O], "action", "old_loc", "old_scale" [T, B, A],
        "old_log_prob", "reward", "done" [T, B]); `last_obs` [B, O]: the observation after it.
        """
        p = self.config.ppo
        intrinsic = self.curiosity(state, data)
        rewards = data["reward"] + intrinsic

        # The loss uses the statistics the rollout acted with, and this rollout's observations
        # enter them after the epochs: updated first (as Brax does), they moved the policy before
        # any gradient step, the old/new KL was 7.8 in the first iteration of an H100 run and the
        # adaptive schedule held the learning rate at its floor.
        normalizer = state.normalizer
        values = self.networks.value_network.apply(normalizer, state.value_params, data["obs"])
        bootstrap = self.networks.value_network.apply(normalizer, state.value_params, last_obs)
        target_value, advantage = gae(rewards, values, data["done"], bootstrap,
                                      gae_lambda=p.gae_lambda, discount=p.discount)
        raw_advantage = advantage
        if p.normalize_advantage:
            advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)

        samples = dict(obs=data["obs"], action=data["action"], old_log_prob=data["old_log_prob"],
                       old_loc=data["old_loc"], old_scale=data["old_scale"], advantage=advantage,
                       target_value=target_value, old_value=values)
        # Env-major [B * T, ...]: each device's envs stay one contiguous block.
        samples = jax.tree_util.tree_map(
            lambda x: self._split(x.swapaxes(0, 1).reshape((-1,) + x.shape[2:]), 0), samples)
        n = self.steps_per_iteration

        def epoch(state, key):
            permutation_key, loss_key = jax.random.split(key)
            order = jax.random.permutation(permutation_key, n)
            minibatches = jax.tree_util.tree_map(
                lambda x: self._split(x[order].reshape((p.num_minibatches, -1) + x.shape[1:]), 1),
                samples)
            return jax.lax.scan(
                lambda s, mb_key: self._minibatch_step(s, mb_key[0], mb_key[1]), state,
                (minibatches, jax.random.split(loss_key, p.num_minibatches)))

        with jax.default_matmul_precision(p.matmul_precision):
            state, parts = jax.lax.scan(epoch, state, jax.random.split(rng, p.num_epochs))
        state = state.replace(normalizer=running_statistics.update(normalizer, data["obs"]),
                              iteration=state.iteration + 1)
        return state, parts, intrinsic, raw_advantage

    def curiosity(self, state: TrainingState, data) -> jax.Array:
        """[T, B] the curiosity reward of a rollout's steps (`data` as in `learn`, its "metrics"
        [T, B] after each step): zero without RND, and zero after arrival unless
        `rnd.pays_after_arrival`."""
        if not self.config.rnd.enabled:
            return jnp.zeros_like(data["reward"])
        intrinsic = self.intrinsic_reward(state, data["obs"], data["action"])
        if self.config.rnd.pays_after_arrival:
            return intrinsic
        if "arrived" not in data["metrics"]:
            raise ValueError(
                "rnd.pays_after_arrival=False needs the env's per-step metric 'arrived', and "
                f"{type(self.env).__name__} reports only {sorted(data['metrics'])}")
        return intrinsic * (1.0 - data["metrics"]["arrived"])

    def intrinsic_reward(self, state: TrainingState, obs, action) -> jax.Array:
        """[...] the curiosity reward added to each step's, `rnd.reward_weight * error(s, a)`, from
        obs [..., O] and action [..., A].

        Per step, not scaled by dt like the env's terms: a measured deviation, 50 times the
        paper's `c_curio = 1.0` as rsl_rl applies it (it multiplies the weight by the control
        step, in `resolve_rnd_config` or, in older versions, the runner's constructor; its reward
        is the L2 norm of M1 - M2, ours the paper's mean absolute error). As a rate (x dt, `rnd.reward_weight=0.02` here) it paid ~0.3 per
        episode for trying a gap against 50 for a fall, and checkpoint 3031 stayed at the first
        gap. After 222 CPU iterations from 3031, per step it reached 96 of 512 level-0 targets 2 m
        away, against 26 for a control at the rate (`results/rnd_weight_cpu.md`).
        """
        return self.config.rnd.reward_weight * self.rnd.error(
            state.rnd_predictor_params, state.rnd_target_params, state.normalizer, obs, action)

    def _split(self, x, axis: int):
        """`x` with its axis `axis` split over the devices (each computes its part of a gradient)."""
        return jax.lax.with_sharding_constraint(x, parallel.split_envs(self.mesh, axis))

    def _rollout_metrics(self, data, intrinsic) -> dict:
        done = data["done"]
        episodes = jnp.sum(done)
        per_episode = lambda x: jnp.sum(x * done) / jnp.maximum(episodes, 1.0)
        out = {"reward/extrinsic_per_step": jnp.mean(data["reward"]),
               "reward/intrinsic_per_step": jnp.mean(intrinsic), "episodes": episodes}
        for name, value in data["metrics"].items():
            if name.startswith(EPISODE_METRICS_PREFIX):
                out["episode/" + name[len(EPISODE_METRICS_PREFIX):]] = per_episode(value)
            elif name in EPISODE_METRICS:
                out["episode/" + name] = per_episode(value)
        term_sums = [v for k, v in data["metrics"].items() if k.startswith(EPISODE_METRICS_PREFIX)]
        if term_sums:
            out["episode/return"] = per_episode(sum(term_sums))
        if "level" in data["metrics"]:
            out["level/mean"] = jnp.mean(data["metrics"]["level"][-1])
            out["level/max"] = jnp.max(data["metrics"]["level"][-1])
            out["level/histogram"] = jnp.mean(data["metrics"]["level_hist"][-1], axis=0)
            out.update(self._per_level_outcomes(data))
        if "frontier_level" in data["metrics"]:  # the curriculum's band, above review episodes
            out["level/frontier_mean"] = jnp.mean(data["metrics"]["frontier_level"][-1])
            out["level/frontier_max"] = jnp.max(data["metrics"]["frontier_level"][-1])
        return out

    @staticmethod
    def _per_level_outcomes(data) -> dict:
        """Success, arrival, fall and remaining-distance ratio of the episodes that ended on each
        level ([num_levels] each, NaN where none ended): the means over all levels mix the
        curriculum's spread into them."""
        ended = data["done"][..., None] * data["metrics"]["level_hist"]  # [T, B, L]
        count = jnp.sum(ended, axis=(0, 1))
        out = {"level/episodes": count}
        for name in ("success", "arrived", "fell", "distance_ratio"):
            total = jnp.sum(data["metrics"][name][..., None] * ended, axis=(0, 1))
            out["level/" + name] = jnp.where(count > 0, total / jnp.maximum(count, 1.0), jnp.nan)
        return out
