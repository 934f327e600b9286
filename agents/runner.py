"""The training run: build, calibrate or resume, iterate, log, checkpoint.

Used by `run_generalist.py` and `run_specialist.py`. A run lives in one workdir:
  checkpoints/<iteration>/   orbax steps (training state, curriculum state, config and shapes)
  metrics.jsonl              one JSON line of metrics per iteration
  tb/                        TensorBoard events
Restarting with the same workdir resumes from its latest checkpoint; Ctrl-C saves one and stops.
"""

from __future__ import annotations

import json
import math
import pathlib
import signal
import time

import jax
import jax.numpy as jnp
import numpy as np
from absl import logging as absl_logging
from ml_collections import config_dict

import envs
from agents import checkpoint, parallel
from agents.ppo import Trainer
from envs import curriculum


def _curriculum_state(env_state) -> dict:
    """What a checkpoint keeps of the curriculum: each env's frontier (saved as "band"; the band
    its episodes start from on resume) and the random-action baseline."""
    return {"band": env_state.info["frontier"],
            "random_baseline": env_state.info["random_baseline"][0]}


def _start_envs(trainer: Trainer, rng, bands=None, random_baseline=None):
    """Fresh envs on `bands` (resume; a saved band array of any length) or the env's initial ones,
    carrying the curriculum's `random_baseline` when given; one pass over the envs."""
    env = trainer.env
    num_envs = trainer.config.ppo.num_envs
    keys = jax.random.split(rng, num_envs)
    if bands is None:
        reset, per_env = env.reset, (keys,)
    else:
        bands = jnp.asarray(bands)
        if bands.shape != (num_envs,):  # another env count: draw bands from the saved histogram
            bands = jax.random.choice(rng, bands, (num_envs,))
        reset, per_env = env.reset_on_band, (keys, bands.astype(jnp.int32))
    baseline = None if random_baseline is None else np.asarray(random_baseline)

    def one_env(*args):
        state = reset(*args)
        if baseline is None:
            return state
        info = dict(state.info)
        info["random_baseline"] = jnp.broadcast_to(baseline, info["random_baseline"].shape)
        return state.replace(info=info)
    return trainer.map_envs(one_env, *per_env)


def _format_eta(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    minutes = int(seconds // 60)
    return f"{minutes // 60}h{minutes % 60:02d}m" if minutes >= 60 else f"{minutes}m{int(seconds % 60):02d}s"


def _scalars(metrics: dict) -> dict:
    out = {}
    for key, value in metrics.items():
        value = np.asarray(value)
        if value.ndim == 0:
            out[key] = float(value)
        else:
            out[key] = [float(v) for v in value.ravel()]
    return out


def initial_state_from(init: str, trainer: Trainer, state, meta_expected: dict):
    """(state, the checkpoint's step, fresh, the checkpoint's meta): the generalist's networks and
    optimizer in `state`, whose counters start at 0; `fresh` is (checkpoint's, config's) predictor
    hidden sizes where a fresh RND predictor was started (below), else None.

    Kept: policy, value, normalizer (the specialist starts from the generalist's behaviour and
    values, seen through the same normalization), both RND networks (the predictor already knows
    the generalist's familiar state-action pairs, so curiosity points at what the new terrain adds),
    the Adam moments and, under the adaptive schedule, the learning rate (rsl_rl's default on
    load). Fresh moments make Adam's first steps lr-sized on every weight whatever its gradient:
    at the config's 1e-3 the first Stepping-Beams iteration from 3603 moved the policy by a KL of
    5.5 per update and left it so asymmetric that 99.9 % of the mirrored samples were clipped
    30 iterations later (results/sb_finetune_vs_scratch_cpu.md). A fixed schedule keeps the
    config's rate. Reset: the iteration counter (the specialist's own, from 0).

    A config whose `rnd.predictor_hidden_sizes` differ from the checkpoint's keeps `state`'s fresh
    predictor, with zero Adam moments for it, and everything else as above: the A/B of a wider
    predictor from a trained policy (results/rnd_predictor_capacity_cpu.md). Adam's step count is
    shared, so the new predictor's first steps are ~3x the learning rate until its second moment
    builds up; they move only the predictor.
    """
    step, meta = checkpoint.read_meta(init)
    checkpoint.check_compatible(meta, meta_expected, init, fresh_predictor=True)
    saved_predictor = checkpoint.rnd_differences(meta, meta_expected).get("predictor_hidden_sizes")
    template = state if saved_predictor is None else with_predictor(
        state, trainer.rnd.predictor, saved_predictor[0], trainer.rnd.input_size)
    _, restored, _ = checkpoint.restore(init, checkpoint_template(template, meta), step)
    s = restored["training"]
    kept = dict(policy_params=s.policy_params, value_params=s.value_params,
                normalizer=s.normalizer, rnd_predictor_params=s.rnd_predictor_params,
                rnd_target_params=s.rnd_target_params, optimizer_state=s.optimizer_state)
    if saved_predictor is not None:
        kept["rnd_predictor_params"] = state.rnd_predictor_params
        kept["optimizer_state"] = _with_predictor_moments(
            s.optimizer_state, *_predictor_moments(state.optimizer_state))
    if trainer.config.ppo.schedule == "adaptive":
        kept["learning_rate"] = s.learning_rate
    return state.replace(**kept), step, saved_predictor, meta


def _predictor_moments(optimizer_state):
    """Adam's (mu, nu) of the RND predictor, the third of the parameter tuple (policy, value,
    predictor) that `Trainer` optimizes."""
    adam = optimizer_state[1].inner_state[0]
    return adam.mu[2], adam.nu[2]


def _with_predictor_moments(optimizer_state, mu, nu):
    """The optimizer state with the RND predictor's Adam moments replaced by (mu, nu)."""
    clip_state, adam_state = optimizer_state
    adam, *rest = adam_state.inner_state
    adam = adam._replace(mu=(*adam.mu[:2], mu), nu=(*adam.nu[:2], nu))
    return clip_state, adam_state._replace(inner_state=(adam, *rest))


def with_predictor(state, predictor, hidden_sizes, input_size: int):
    """`state` with an RND predictor of other `hidden_sizes` (zero parameters and moments): a
    restore template for a checkpoint whose predictor has those sizes."""
    params = predictor.clone(hidden_sizes=tuple(hidden_sizes)).init(
        jax.random.PRNGKey(0), jnp.zeros((1, input_size)))
    zeros = jax.tree_util.tree_map(jnp.zeros_like, params)
    return state.replace(rnd_predictor_params=zeros, optimizer_state=_with_predictor_moments(
        state.optimizer_state, zeros, zeros))


def env_steps_of(meta: dict, ckpt_dir: str) -> int:
    """Env-steps done by a checkpoint's run (its meta's `env_steps`, saved with every checkpoint
    since 2026-12-15); a checkpoint without it cannot be resumed with a true count."""
    if "env_steps" not in meta:
        raise ValueError(f"checkpoint {ckpt_dir} has no env_steps in its meta (saved before "
                         f"2026-12-15?), so a resumed run would miscount its env-steps; start a "
                         f"new workdir instead (run_specialist.py --init {ckpt_dir} starts from "
                         f"its weights)")
    return int(meta["env_steps"])


def _optimizer_note(meta: dict) -> str:
    """What the start-up log adds for a step that scripts/slim_checkpoint.py shipped without its
    Adam moments (nothing for any other step)."""
    if not meta.get("optimizer_reset"):
        return ""
    return "; its Adam moments were reset when it was shipped (scripts/slim_checkpoint.py)"


def checkpoint_template(state, meta: dict) -> dict:
    """The structure a run saves, {"training", "curriculum"}, sized by the saved run's `meta`.

    Arrays are restored with the template's shardings: `state`'s, and single-device arrays for the
    curriculum (each process reads the whole of it).
    """
    terrain = meta["config"]["env"]["terrain"]
    num_bands = 1 if terrain["name"] == "flat" else len(terrain["levels"])
    return {"training": state,
            "curriculum": {"band": jnp.zeros(meta["config"]["ppo"]["num_envs"], jnp.int32),
                           "random_baseline": jnp.zeros(num_bands)}}


def _stop_on_sigterm():
    """Makes SIGTERM stop the run as Ctrl-C does (save, then raise KeyboardInterrupt): a run started
    in the background (`setsid nohup ... &`) ignores SIGINT. Returns the previous handler."""
    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")
    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        return None


def run(config: config_dict.ConfigDict, workdir: str | pathlib.Path, init: str | None = None,
        log=print) -> dict:
    """Trains `config` in `workdir` (resuming if it holds checkpoints); returns the last metrics."""
    absl_logging.set_verbosity(absl_logging.WARNING)  # orbax logs every save step at INFO
    parallel.initialize_distributed(config.parallel)
    main_process = jax.process_index() == 0
    if not main_process:
        log = lambda *args: None  # noqa: E731  (one process reports)
    workdir = pathlib.Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    mesh = parallel.make_mesh(config.parallel.num_devices)
    env = envs.make(config.env_name, config.env)
    trainer = Trainer(env, config, mesh)
    meta = checkpoint.meta_of(config, env.observation_size, env.action_size)
    ckpt_dir = workdir / "checkpoints"
    mngr = checkpoint.manager(ckpt_dir, config.run.max_checkpoints)
    rng = jax.random.PRNGKey(config.run.seed)
    init_key, env_key, calibration_key, rng = jax.random.split(rng, 4)
    state = trainer.place(trainer.init(init_key))

    if mngr.latest_step() is not None:
        step, saved_meta = checkpoint.read_meta(ckpt_dir)
        checkpoint.check_compatible(saved_meta, meta, str(ckpt_dir))
        env_steps = env_steps_of(saved_meta, str(ckpt_dir))
        _, restored, _ = checkpoint.restore(ckpt_dir, checkpoint_template(state, saved_meta), step)
        state = trainer.place(restored["training"])
        saved = parallel.to_host(restored["curriculum"])
        env_state = _start_envs(trainer, env_key, saved["band"], saved["random_baseline"])
        rng = jax.random.fold_in(rng, int(state.iteration))
        log(f"resumed {ckpt_dir} at iteration {int(state.iteration)} "
            f"({env_steps / 1e6:.2f}M env-steps)" + _optimizer_note(saved_meta))
    else:
        if init is not None:
            state, init_step, fresh, init_meta = initial_state_from(init, trainer, state, meta)
            state = trainer.place(state)
            log(f"initialised actor, critic, normalizer, RND and optimizer from {init} "
                f"(iteration {init_step}, learning rate {float(state.learning_rate):.1e})"
                + (f"; a fresh RND predictor {tuple(fresh[1])} (the checkpoint's is "
                   f"{tuple(fresh[0])})" if fresh else "")
                + _optimizer_note(init_meta))
        baseline = None
        if config.env.curriculum.mode == "relaxed":
            start = time.time()
            baseline = jax.jit(curriculum.measure_random_baseline, static_argnums=(0, 1))(
                env, config.run.calibration_envs, calibration_key)
            log(f"random-action baseline per band (remaining distance ratio): "
                f"{np.round(np.asarray(baseline), 3).tolist()} ({time.time() - start:.0f} s)")
        env_state = _start_envs(trainer, env_key, random_baseline=baseline)
        env_steps = 0

    log(f"training on {mesh.size} {mesh.devices.flat[0].platform} device(s), "
        f"{config.ppo.num_envs // mesh.size} envs each, hidden layers in {meta['compute_dtype']}")
    writer = _tensorboard(workdir) if main_process else None
    metrics_file = open(workdir / "metrics.jsonl", "a") if main_process else None
    total = config.run.num_iterations
    start_iteration = int(state.iteration)
    started = time.time()
    metrics = {}
    previous_sigterm = _stop_on_sigterm()
    try:
        for iteration in range(start_iteration, total):
            iteration_key = jax.random.fold_in(rng, iteration)
            t0 = time.time()
            state, env_state, metrics = trainer.iteration(state, env_state, iteration_key)
            metrics = _scalars(jax.device_get(metrics))
            seconds = time.time() - t0
            env_steps += trainer.steps_per_iteration
            metrics.update(iteration=iteration + 1, env_steps=env_steps,
                           steps_per_second=trainer.steps_per_iteration / seconds,
                           wall_time=time.time() - started)
            if metrics_file is not None:
                metrics_file.write(json.dumps(metrics) + "\n")
                metrics_file.flush()
            if writer is not None:
                for key, value in metrics.items():
                    if isinstance(value, float):
                        writer.add_scalar(key, value, iteration + 1)
            done = iteration + 1 - start_iteration
            if done == 2 and trainer.compilations > 1:
                log("warning: the second iteration compiled again (a state leaf changed type or "
                    "sharding); the timings include compilation")
            elapsed = time.time() - started
            to_finish = elapsed / done * (total - iteration - 1)
            time_limited = config.run.time_limit_minutes > 0
            to_limit = 60 * config.run.time_limit_minutes - elapsed  # the run stops at the sooner
            eta = (f"{_format_eta(max(to_limit, 0.0))} (time limit)"
                   if time_limited and to_limit < to_finish else _format_eta(to_finish))
            # With review episodes the episodes' levels sit below the curriculum's frontier.
            frontier = (f", frontier {metrics['level/frontier_mean']:.2f}"
                        if "level/frontier_mean" in metrics else "")
            log(f"it {iteration + 1}/{total} | steps {metrics['env_steps'] / 1e6:.2f}M | "
                f"{metrics['steps_per_second']:,.0f} steps/s | "
                f"reward {metrics['reward/extrinsic_per_step']:+.4f} "
                f"(+{metrics['reward/intrinsic_per_step']:.4f} rnd) | "
                f"return {metrics.get('episode/return', float('nan')):+.2f} | "
                f"level {metrics.get('level/mean', float('nan')):.2f} "
                f"(max {metrics.get('level/max', float('nan')):.0f}{frontier}) | "
                f"success {metrics.get('episode/success', float('nan')):.2f} "
                f"(arrived {metrics.get('episode/arrived', float('nan')):.2f}) | "
                f"episode {metrics.get('episode/episode_time', float('nan')):.2f} s | "
                f"fell {metrics.get('episode/fell', float('nan')):.2f} | "
                f"blow-ups {metrics.get('episode/blowup', float('nan')):.3f} | "
                f"lr {metrics['learning_rate']:.1e} | ETA {eta}")
            out_of_time = time_limited and to_limit < 0
            if (iteration + 1) % config.run.save_every == 0 or iteration + 1 == total or out_of_time:
                checkpoint.save(mngr, iteration + 1, {"training": state,
                                                      "curriculum": _curriculum_state(env_state)},
                                dict(meta, env_steps=env_steps))
            if out_of_time:
                log(f"time limit of {config.run.time_limit_minutes} min reached: saved iteration "
                    f"{iteration + 1}; run again with the same workdir to resume")
                break
    except KeyboardInterrupt:
        if mngr.latest_step() != int(state.iteration):
            log(f"interrupted: saving iteration {int(state.iteration)}")
            checkpoint.save(mngr, int(state.iteration),
                            {"training": state, "curriculum": _curriculum_state(env_state)},
                            dict(meta, env_steps=env_steps), wait=True)
        raise
    finally:
        if previous_sigterm is not None:
            signal.signal(signal.SIGTERM, previous_sigterm)
        mngr.wait_until_finished()
        if metrics_file is not None:
            metrics_file.close()
        if writer is not None:
            writer.close()
    return metrics


def _tensorboard(workdir: pathlib.Path):
    try:
        from tensorboardX import SummaryWriter
    except ImportError:  # optional: the JSON-lines log has everything
        return None
    return SummaryWriter(str(workdir / "tb"))
