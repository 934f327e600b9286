"""Throughput of the simulation: env-steps/s of the bare physics and of the full env step.

    python bench.py [--envs 1024 4096 8192] [--steps 100] [--train] [--out FILE]
    python bench.py --scaling 1 2 4 --envs 4096 --out results/scaling.json   # several GPUs
    python bench.py --train --envs 8192 --set env.sim.ls_iterations=4 --out results/v.json  # a variant
    python bench.py --envs 4096 --variants env.sim.iterations=3 env.sim.iterations=2,env.sim.ls_iterations=4
    python bench.py --envs 4096 --learn --variants ppo.compute_dtype=bfloat16
    python bench.py --envs 4096 --learn --profile --out results/profile_learn.json   # or --train

(a) `physics`: `decimation` x `mjx.step` per env step, under the PD law holding the default pose,
    vmapped over the batch: what one control step of simulation costs with nothing else.
(b) `env`: the full `NavigationEnv.step` (PD physics, probes, observations with the height scan,
    rewards, curriculum and auto-reset), zero actions.
    With `--action-noise STD`, (a) and (b) act `STD * N(0, 1)` actions (PD targets the default pose
    plus `action_scale` times them), as a policy of that std explores: MJX's constraint solver
    stops iterating once every env of the batch has converged, which robots holding still may
    reach sooner than walking ones, so (a) at 0 may be faster than the physics inside training.
(c) `train` (with `--train`): one whole PPO iteration of configs/se.py (48-step rollout, RND, GAE,
    5 epochs x 4 minibatches augmented 4x), as env-steps per second of wall time.
(d) `--scaling`: (c) on 1, 2, ... devices at the same envs per device (data parallel,
    agents/parallel.py), with the speed-up over the first count.
(e) `--variants`: (a) alone for the config as given and then for each variant (comma-separated
    KEY=VALUE groups, on top of `--set`), each variant of the env settings on a freshly built env,
    with the rate over the first: solver settings compared in one process on one GPU. With
    `--learn`, the learning step alone (RND, GAE, the augmented epochs) on a random rollout
    instead, e.g. `ppo.compute_dtype=bfloat16`; with `--train`, whole training iterations (c).
(f) `--profile`: where the time of one call of (a) goes (with `--learn` of the learning step,
    with `--train` of a whole training iteration): the JAX profiler's trace summarized per
    timeline (on a GPU, per stream: kernels) as the ops with the most time, their counts and
    kinds (matmul, copy, gather/scatter, fusion, ...); the raw trace beside `--out`.

Both start from the env's reset states on the Stones-Everywhere grid and run `--steps` steps inside
one `jax.lax.scan`; the time excludes compilation (one warm-up call first). `--set KEY=VALUE`
(repeatable) changes configs/se.py's values, for timing variants (solver iterations, decimation,
...). Writes a JSON with the device, versions, date, the overrides and the numbers.
"""

from __future__ import annotations

import argparse
import ast
import datetime
import json
import pathlib
import time

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from ml_collections import config_dict

import envs
from agents import networks
from envs import anymal_d


def _timed(fn, *args, repeats: int = 2) -> float:
    """Seconds of one call of a compiled `fn`, the best of `repeats` after a warm-up call."""
    jax.block_until_ready(fn(*args))
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - start)
    return best


def _actions(env, num_envs: int, steps: int, action_noise: float, seed: int) -> jax.Array:
    """[steps, num_envs, A] actions `action_noise * N(0, 1)` (zeros at 0)."""
    shape = (steps, num_envs, env.action_size)
    return action_noise * jax.random.normal(jax.random.PRNGKey(seed + 7), shape)


def _physics_call(env, num_envs: int, steps: int, seed: int = 0, action_noise: float = 0.0):
    """(a) as a compiled call, its arguments and the envs' reset states (`bench_env` steps them too):
    `steps` control steps of bare physics (`decimation` x `mjx.step` under the PD law, its target
    the default pose plus `action_scale` x `_actions`) from the reset states."""
    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(seed), num_envs))
    c = env.config
    default_pose = jnp.asarray(anymal_d.DEFAULT_JOINT_POS)

    def physics_step(data, action):
        env.use_collider()
        target = default_pose + c.control.action_scale * action

        def substep(data, _):
            torque = c.control.kp * (target - data.qpos[7:]) - c.control.kd * data.qvel[6:]
            torque = jnp.clip(torque, -anymal_d.EFFORT_LIMIT, anymal_d.EFFORT_LIMIT)
            return mjx.step(env.mjx_model, data.replace(ctrl=torque)), None
        return jax.lax.scan(substep, data, None, length=c.sim.decimation)[0]

    @jax.jit
    def physics_rollout(data, actions):
        return jax.lax.scan(lambda d, a: (jax.vmap(physics_step)(d, a), None), data,
                            actions)[0].qpos

    actions = _actions(env, num_envs, steps, action_noise, seed)
    return physics_rollout, (states.pipeline_state, actions), states


def bench_env(env, num_envs: int, steps: int, seed: int = 0, physics_only: bool = False,
              action_noise: float = 0.0) -> dict:
    physics_rollout, args, states = _physics_call(env, num_envs, steps, seed, action_noise)
    actions = args[1]

    @jax.jit
    def env_rollout(state, actions):
        return jax.lax.scan(lambda s, a: (jax.vmap(env.step)(s, a), None), state, actions)[0].obs

    physics_s = _timed(physics_rollout, *args)
    row = {"num_envs": num_envs, "steps": steps, "action_noise": action_noise,
           "physics_steps_per_s": num_envs * steps / physics_s}
    if physics_only:
        return row
    env_s = _timed(env_rollout, states, actions)
    return dict(row, env_steps_per_s=num_envs * steps / env_s,
                env_over_physics_time=env_s / physics_s)


def _trainer(env, config, num_envs: int, seed: int, num_devices: int = 1):
    """A trainer for `config` at `num_envs` envs over `num_devices` devices, and its placed
    initial state."""
    from agents import parallel
    from agents.ppo import Trainer

    config = config_dict.ConfigDict(config.to_dict())
    config.ppo.num_envs = num_envs
    trainer = Trainer(env, config, parallel.make_mesh(num_devices))
    return trainer, trainer.place(trainer.init(jax.random.PRNGKey(seed)))


def _train_call(env, config, num_envs: int, seed: int = 0, num_devices: int = 1):
    """(c) as a compiled call (`Trainer.iteration`: rollout, RND, GAE, the augmented epochs), its
    arguments (the initial training state, the envs' reset states, a key) and the trainer."""
    trainer, state = _trainer(env, config, num_envs, seed, num_devices)
    env_state = trainer.reset_envs(jax.random.PRNGKey(seed + 1))
    return trainer.iteration, (state, env_state, jax.random.PRNGKey(2)), trainer


def bench_train(env, config, num_envs: int, num_devices: int = 1, seed: int = 0) -> dict:
    """Env-steps/s of whole training iterations (the second and third, after compilation), the
    envs split over `num_devices` devices."""
    iteration, args, trainer = _train_call(env, config, num_envs, seed, num_devices)
    state, env_state, _ = iteration(*args)
    jax.block_until_ready(state)
    start = time.perf_counter()
    for i in range(2):
        state, env_state, metrics = trainer.iteration(state, env_state, jax.random.PRNGKey(3 + i))
    jax.block_until_ready(metrics)
    seconds = (time.perf_counter() - start) / 2
    # More than one compiled version means the timed calls compiled again: the 2026-12-14 H100
    # figures (12.7k env-steps/s at 4096 envs, against 191k in the training log) were such.
    if trainer.compilations != 1:
        raise RuntimeError(f"the training iteration compiled {trainer.compilations} times: the "
                           f"timing includes compilation (some state leaf changed type or sharding)")
    return {"train_seconds_per_iteration": seconds,
            "train_steps_per_s": trainer.steps_per_iteration / seconds}


def _learn_call(env, config, num_envs: int, seed: int = 0):
    """The learning step (`Trainer.learn`: RND reward, GAE, the epochs of augmented minibatches,
    the normalizer update) as a compiled call, its arguments (a random rollout of a training
    iteration's shape) and the trainer."""
    trainer, state = _trainer(env, config, num_envs, seed)
    steps, obs_size, action_size = config.ppo.unroll_length, env.observation_size, env.action_size
    keys = jax.random.split(jax.random.PRNGKey(seed + 1), 4)
    action = jax.random.normal(keys[1], (steps, num_envs, action_size))
    scale = jnp.full_like(action, config.ppo.init_noise_std)
    data = dict(obs=jax.random.normal(keys[0], (steps, num_envs, obs_size)), action=action,
                old_loc=jnp.zeros_like(action), old_scale=scale,
                old_log_prob=jnp.full((steps, num_envs), -float(action_size)),
                reward=jax.random.normal(keys[2], (steps, num_envs)),
                done=(jax.random.uniform(keys[3], (steps, num_envs)) < 0.01).astype(jnp.float32),
                # No robot arrives: curiosity on every step, its full cost.
                metrics={"arrived": jnp.zeros((steps, num_envs))})
    learn = jax.jit(lambda state, data, rng: trainer.learn(state, data, data["obs"][-1], rng)[0])
    return learn, (state, data, jax.random.PRNGKey(2)), trainer


def bench_learn(env, config, num_envs: int, seed: int = 0) -> dict:
    """Seconds of the learning step alone on a random rollout of a training iteration's shape:
    how much of (c) is not simulation."""
    learn, args, trainer = _learn_call(env, config, num_envs, seed)
    seconds = _timed(learn, *args)
    return {"learn_seconds_per_iteration": seconds,
            "learn_samples_per_s": trainer.steps_per_iteration / seconds}


# Op-name patterns of the profile's categories, in order; the first that matches names the kind.
OP_KINDS = (("matmul", ("gemm", "cublas", "cutlass", "xmma", "wgmma", "matmul", "dot")),
            ("custom_call", ("custom-call", "custom_call")),
            ("copy", ("memcpy", "memset", "copy", "transpose")),
            ("gather_scatter", ("gather", "scatter", "dynamic-slice", "dynamic_slice",
                                "dynamic-update", "dynamic_update")),
            ("sort", ("sort",)),
            ("reduce", ("reduce",)),
            ("fusion", ("fusion",)))


def op_kind(name: str) -> str:
    """The category of a traced op or kernel by its name (`OP_KINDS`), "other" if none."""
    lower = name.lower()
    return next((kind for kind, parts in OP_KINDS if any(p in lower for p in parts)), "other")


def _self_times(line) -> list[float]:
    """Each event's own time on its timeline, in order: every instant goes to the innermost event
    running then (the one that started last), so nested events are subtracted from their parent,
    two that overlap without nesting (a GPU stream's kernels may, by a few microseconds) share
    their overlap instead of both claiming it, and the own times sum to the busy time."""
    import heapq

    order = sorted(range(len(line)), key=lambda i: (line[i]["ts"], -line[i]["dur"]))
    ends = [line[i]["ts"] + line[i]["dur"] for i in range(len(line))]
    times = sorted({t for e, end in zip(line, ends) for t in (e["ts"], end)})
    own = [0.0] * len(line)
    running: list = []  # heap of (-start, end, index): the innermost running event on top
    nxt = 0
    for start, stop in zip(times, times[1:]):
        while nxt < len(order) and line[order[nxt]]["ts"] <= start:
            i = order[nxt]
            heapq.heappush(running, (-line[i]["ts"], ends[i], i))
            nxt += 1
        while running and running[0][1] <= start:
            heapq.heappop(running)
        if running:
            own[running[0][2]] += stop - start
    return own


def summarize_trace(events, top: int = 25, lines: int = 8) -> list[dict]:
    """Per timeline of a Chrome/Perfetto trace (`traceEvents`): its busy seconds (the union of its
    events), and the `top` event names by summed self time (nested events subtracted) with their
    count, share of the busy time and kind (`op_kind`), summed per kind as well. `lines`
    timelines: the device's (on a GPU its streams, whose events are the kernels) with the most
    events first, then the host's with the most time in named ops (fusions, copies, ...), Python's
    last."""
    process = {e["pid"]: e["args"]["name"] for e in events
               if e.get("ph") == "M" and e.get("name") == "process_name"}
    thread = {(e["pid"], e["tid"]): e["args"]["name"] for e in events
              if e.get("ph") == "M" and e.get("name") == "thread_name"}
    per_line: dict = {}
    for e in events:
        if e.get("ph") == "X" and "dur" in e:
            per_line.setdefault((e["pid"], e["tid"]), []).append(e)
    out = []
    for key, line in per_line.items():
        own_times = _self_times(line)
        busy = sum(own_times) / 1e6  # the own times tile the union of the events
        by_name: dict = {}
        for e, own in zip(line, own_times):
            seconds, count = by_name.get(e["name"], (0.0, 0))
            by_name[e["name"]] = (seconds + own / 1e6, count + 1)
        kind = {name: op_kind(name) for name in by_name}
        kinds: dict = {}
        for name, (seconds, _) in by_name.items():
            kinds[kind[name]] = kinds.get(kind[name], 0.0) + seconds
        ranked = sorted(by_name.items(), key=lambda item: -item[1][0])[:top]
        out.append(dict(
            process=process.get(key[0], str(key[0])), thread=thread.get(key, str(key[1])),
            busy_seconds=busy, events=len(line),
            summed_seconds_by_kind=dict(sorted(kinds.items(), key=lambda item: -item[1])),
            top=[dict(name=name, kind=kind[name], seconds=seconds, count=count,
                      share_of_busy=seconds / busy if busy else 0.0)
                 for name, (seconds, count) in ranked]))

    def rank(row):
        # A GPU's stream of kernels has the most events; its "XLA Modules" line has one per call.
        on_device = "/device:" in row["process"]
        named = sum(v for k, v in row["summed_seconds_by_kind"].items() if k != "other")
        return (not on_device, row["thread"] == "python", -(row["events"] if on_device else named))
    return sorted(out, key=rank)[:lines]


def profile_call(fn, args, top: int = 25, keep_trace: pathlib.Path | None = None) -> dict:
    """Traces one call of a compiled `fn` (after a warm-up call) with the JAX profiler and
    summarizes its trace (`summarize_trace`), with the call's wall seconds. `keep_trace`: where to
    copy the gzipped Perfetto trace, to summarize again (`summarize_trace`) or open in Perfetto."""
    import glob
    import gzip
    import shutil
    import tempfile

    jax.block_until_ready(fn(*args))
    with tempfile.TemporaryDirectory() as trace_dir:
        with jax.profiler.trace(trace_dir, create_perfetto_trace=True):
            start = time.perf_counter()
            jax.block_until_ready(fn(*args))
            seconds = time.perf_counter() - start
        paths = glob.glob(f"{trace_dir}/**/perfetto_trace.json.gz", recursive=True)
        if not paths:
            raise RuntimeError(f"the JAX profiler wrote no perfetto_trace.json.gz under "
                               f"{trace_dir}")
        if keep_trace is not None:
            shutil.copyfile(paths[0], keep_trace)
        with gzip.open(paths[0]) as f:
            trace = json.load(f)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    return {"call_seconds": seconds, "timelines": summarize_trace(events, top)}


def apply_overrides(config: config_dict.ConfigDict, pairs) -> config_dict.ConfigDict:
    """`config` with each "dotted.key=value" of `pairs` set (values as Python literals)."""
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep:
            raise ValueError(f"--set takes KEY=VALUE, got {pair!r}")
        *parents, leaf = key.split(".")
        node = config
        try:
            for name in parents:
                node = node[name]
            node[leaf]  # noqa: B018  (must exist)
        except (KeyError, TypeError):
            raise ValueError(f"--set {pair!r}: the config has no key {key!r}") from None
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text
        try:
            node[leaf] = value
        except TypeError as error:
            raise ValueError(f"--set {pair!r}: {error}") from None
    return config


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--envs", type=int, nargs="+", default=[1024, 4096, 8192])
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--train", action="store_true", help="also time a training iteration")
    parser.add_argument("--scaling", type=int, nargs="+", metavar="DEVICES",
                        help="instead: time training on these device counts, each with --envs[0] "
                             "envs per device")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a value of configs/se.py, e.g. env.sim.iterations=2")
    parser.add_argument("--variants", nargs="+", metavar="KEY=VALUE[,KEY=VALUE]",
                        help="instead: time the bare physics of the config and of each variant")
    parser.add_argument("--learn", action="store_true",
                        help="with --variants or --profile: the learning step instead of the "
                             "physics")
    parser.add_argument("--profile", action="store_true",
                        help="instead: trace one call of (a) (--steps steps), with --learn of the "
                             "learning step, with --train of a whole training iteration, at "
                             "--envs[0] envs, and summarize where the time goes")
    parser.add_argument("--action-noise", type=float, default=0.0, metavar="STD",
                        help="(a) and (b) act STD x N(0, 1) actions instead of holding the "
                             "default pose (the initial policy explores with 0.5)")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results/bench_env.json"))
    args = parser.parse_args(argv)
    from configs import se
    variants = [[]] + [group.split(",") for group in args.variants or []]
    try:  # every variant's keys are checked before anything is timed
        configs = [apply_overrides(se.get_config(), args.set + v) for v in variants]
    except ValueError as error:
        parser.error(str(error))
    train_config = configs[0]
    config = train_config.env
    env = envs.make(train_config.env_name, config)
    device = jax.devices()[0]
    report = {
        "date": datetime.date.today().isoformat(), "device": device.device_kind,
        "platform": device.platform, "jax": jax.__version__, "mujoco": mujoco.__version__,
        "terrain": f"{config.terrain.name} grid {env.grid.heights.shape}, "
                   f"{config.terrain.resolution} m",
        "sim": config.sim.to_dict(), "overrides": args.set, "action_noise": args.action_noise,
        "compute_dtype": networks.resolve_compute_dtype(train_config.ppo.compute_dtype),
        "results": []}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.profile:
        part = "train" if args.train else "learn" if args.learn else "physics"
        return bench_profile(env, train_config, args.envs[0], args.steps, report, args.out, part,
                             action_noise=args.action_noise)
    if args.scaling:
        return bench_scaling(env, train_config, args.envs[0], args.scaling, report, args.out)
    if args.variants:
        return bench_variants(env, configs, variants, args.envs, args.steps, report, args.out,
                              learn=args.learn, train=args.train, action_noise=args.action_noise)
    print(f"{'envs':>7} {'physics steps/s':>16} {'env steps/s':>12} {'env/physics time':>17}")
    for num_envs in args.envs:
        row = bench_env(env, num_envs, args.steps, action_noise=args.action_noise)
        print(f"{num_envs:>7} {row['physics_steps_per_s']:>16,.0f} {row['env_steps_per_s']:>12,.0f} "
              f"{row['env_over_physics_time']:>17.3f}", flush=True)
        report["results"].append(row)
        # Written before the training iteration is timed: a run cut short there keeps (a) and (b).
        args.out.write_text(json.dumps(report, indent=2))
        if args.train:
            row.update(bench_train(env, train_config, num_envs))
            row["train_over_physics_rate"] = row["train_steps_per_s"] / row["physics_steps_per_s"]
            print(f"{'':>7} training iteration: {row['train_steps_per_s']:,.0f} env-steps/s "
                  f"({row['train_over_physics_rate']:.2f} x physics)", flush=True)
            args.out.write_text(json.dumps(report, indent=2))  # after every size: partial runs count
    print(args.out)


def bench_profile(env, config, num_envs: int, steps: int, report: dict, out: pathlib.Path,
                  part: str = "physics", action_noise: float = 0.0):
    """Where one call's time goes (`profile_call`) at `num_envs` envs: `part` "physics" (`steps`
    steps of bare physics), "learn" (the learning step) or "train" (a whole training iteration);
    prints the first timeline's top ops (on a GPU, its kernels). The raw trace goes beside `out`
    as `<stem>.trace.json.gz`."""
    if part == "train":
        fn, args, _ = _train_call(env, config, num_envs)
    elif part == "learn":
        fn, args, _ = _learn_call(env, config, num_envs)
    else:
        fn, args, _ = _physics_call(env, num_envs, steps, action_noise=action_noise)
    trace = out.with_name(out.stem + ".trace.json.gz")
    report.update(part=part, num_envs=num_envs, steps=steps if part == "physics" else None,
                  trace=trace.name, **profile_call(fn, args, keep_trace=trace))
    out.write_text(json.dumps(report, indent=2))
    busiest = report["timelines"][0]
    print(f"{report['part']} at {num_envs} envs: {report['call_seconds']:.3f} s traced; timeline "
          f"{busiest['process']} / {busiest['thread']}: {busiest['busy_seconds']:.3f} s busy, "
          f"{busiest['events']} events")
    print("  by kind: " + ", ".join(f"{kind} {seconds:.3f} s"
                                    for kind, seconds in busiest["summed_seconds_by_kind"].items()))
    for op in busiest["top"][:15]:
        print(f"  {op['seconds']:8.4f} s {op['share_of_busy']:6.1%} x{op['count']:<5} "
              f"{op['kind']:<14} {op['name'][:70]}")
    print(out)


def bench_scaling(env, config, envs_per_device: int, device_counts, report: dict,
                  out: pathlib.Path):
    """Training env-steps/s on each device count at the same envs per device; speed-up vs the first."""
    report.update(envs_per_device=envs_per_device, visible_devices=jax.device_count())
    print(f"{'devices':>7} {'envs':>7} {'train steps/s':>14} {'speed-up':>9}")
    for num_devices in device_counts:
        row = dict(num_devices=num_devices, num_envs=envs_per_device * num_devices,
                   **bench_train(env, config, envs_per_device * num_devices, num_devices))
        row["speedup"] = row["train_steps_per_s"] / (report["results"] or [row])[0]["train_steps_per_s"]
        print(f"{num_devices:>7} {row['num_envs']:>7} {row['train_steps_per_s']:>14,.0f} "
              f"{row['speedup']:>9.2f}", flush=True)
        report["results"].append(row)
        out.write_text(json.dumps(report, indent=2))
    print(out)


def bench_variants(env, configs, variants, env_counts, steps: int, report: dict,
                   out: pathlib.Path, learn: bool = False, train: bool = False,
                   action_noise: float = 0.0):
    """Bare-physics env-steps/s (with `learn`, the learning step's samples/s; with `train`, whole
    training iterations' env-steps/s) of each config (the first: no variant) at each env count,
    and the rate over the first config's at the same count."""
    rate = ("learn_samples_per_s" if learn else "train_steps_per_s" if train
            else "physics_steps_per_s")
    print(f"{'variant':<44} {'envs':>7} {rate:>20} {'vs first':>9}")
    first = {}
    for i, (config, variant) in enumerate(zip(configs, variants)):
        if config.env != configs[0].env:  # a fresh env: sim settings are compiled into the model
            env = envs.make(config.env_name, config.env)
        for num_envs in env_counts:
            if learn:
                timing = bench_learn(env, config, num_envs)
            elif train:
                timing = bench_train(env, config, num_envs)
            else:
                timing = bench_env(env, num_envs, steps, physics_only=True,
                                   action_noise=action_noise)
            row = dict(variant=variant, num_envs=num_envs)
            row.update(timing)
            first.setdefault(num_envs, row[rate])
            row["over_first"] = row[rate] / first[num_envs]
            print(f"{','.join(variant) or '(as configured)':<44} {num_envs:>7} "
                  f"{row[rate]:>20,.0f} {row['over_first']:>9.2f}", flush=True)
            report["results"].append(row)
            out.write_text(json.dumps(report, indent=2))
    print(out)


if __name__ == "__main__":
    main()
