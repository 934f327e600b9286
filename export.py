"""Export a trained policy for deployment: the actor and its observation normalizer, without this
project, Brax or orbax.

    python export.py --ckpt checkpoints/generalist --out exports/generalist

writes three files into `--out` (created if missing; an earlier export there is never overwritten):

* `policy.npz`: the weights as float32 arrays, `obs_mean` [O], `obs_std` [O], then per layer
  `layer{i}_kernel` [in, out] and `layer{i}_bias` [out] (the last layer outputs the action mean).
* `policy.json`: what a robot-side implementation needs besides the weights: the observation layout
  (names, sizes, offsets, units, the height scan's grid) and clip, the activation, the action's
  joint order, default pose, scale and clip, the PD gains and the control period, and where the
  policy came from (checkpoint, iteration, env-steps, the dtype its hidden layers trained in).
* `policy.stablehlo`: the same function, `obs [B, O] float32 -> action [B, A] float32` for any
  batch size B, serialized by `jax.export` (StableHLO); `jax.export.deserialize(bytes).call(obs)`
  runs it on any JAX backend, and StableHLO converts to other runtimes (IREE, TF, ...).

The function is the policy's deterministic action (the Gaussian's mean):
    x = (obs - obs_mean) / obs_std;  x = act(x @ W_i + b_i) for each hidden layer;  a = x @ W + b
and the robot applies `joint target = default_pose + action_scale * clip(a, -action_clip, action_clip)`
through a PD law (`kp`, `kd`) at every physics step. `numpy_policy(directory)` is that formula in
NumPy, the reference a port can be checked against.
"""

from __future__ import annotations

import argparse
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

from agents import checkpoint
from agents.networks import POLICY_MEAN_LAYER

FORMAT = "risky-terrains-policy/1"
FILES = ("policy.npz", "policy.json", "policy.stablehlo")
NUMPY_ACTIVATIONS = {
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
    "relu": lambda x: np.maximum(x, 0.0),
    "swish": lambda x: x / (1.0 + np.exp(-x)),
    "tanh": np.tanh,
}
# Units of the observation blocks (envs/navigation.py's LAYOUT), for the port's side.
OBSERVATION_UNITS = {
    "base_lin_vel": "m/s, base frame", "base_ang_vel": "rad/s, base frame",
    "gravity": "unit vector, base frame", "joint_pos": "rad, minus the default pose",
    "joint_vel": "rad/s", "last_action": "the previous action, clipped to +-action_clip",
    "target_pos": "m, target minus base in the base's yaw frame",
    "target_heading": "(cos, sin) of target heading minus base heading",
    "time_left": "s until the episode ends",
    "height_scan": "m, base height minus terrain height, clipped",
}


def actor_layers(policy_params) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(kernel [in, out], bias [out])] of Brax's Gaussian actor, input to output.

    Brax's `PolicyModuleWithStd` holds an MLP (`MLP_0` with `hidden_0`, `hidden_1`, ...) and the
    mean layer `Dense_0`; its `std_param` (exploration noise) is not part of the deployed policy.
    """
    params = policy_params["params"]
    if "MLP_0" not in params or POLICY_MEAN_LAYER not in params:
        raise ValueError(f"expected Brax's actor layout (MLP_0, {POLICY_MEAN_LAYER}), got "
                         f"{sorted(params)}")
    hidden = params["MLP_0"]
    names = sorted(hidden, key=lambda name: int(name.rsplit("_", 1)[-1]))
    layers = [hidden[name] for name in names] + [params[POLICY_MEAN_LAYER]]
    return [(np.asarray(layer["kernel"], np.float32), np.asarray(layer["bias"], np.float32))
            for layer in layers]


def policy_spec(config, meta: dict, step: int, ckpt_dir: str) -> dict:
    """The `policy.json` contents: the observation and action interface of a trained policy."""
    from envs import anymal_d, navigation
    from terrains import scan

    env = config.env
    layout, offset = [], 0
    for name, size in navigation.LAYOUT:
        layout.append(dict(name=name, size=size, offset=offset, units=OBSERVATION_UNITS[name]))
        offset += size
    if offset != meta["observation_size"]:
        raise ValueError(f"checkpoint {ckpt_dir} has observation size {meta['observation_size']}, "
                         f"this code's layout has {offset}: export it with the commit that trained it")
    return {
        "format": FORMAT,
        "source": dict(checkpoint=str(ckpt_dir), iteration=int(step),
                       env_steps=meta.get("env_steps"), env_name=meta["config"]["env_name"],
                       terrain=env.terrain.name,
                       # The export computes in float32; on checkpoint 3816 bfloat16 and float32
                       # differed by ~5 % of one PPO update's KL (results/compute_dtype.md).
                       hidden_layers_trained_in=meta.get("compute_dtype") or
                       meta["config"]["ppo"].get("compute_dtype", "float32")),
        "observation": dict(
            size=offset, layout=layout, clip=navigation.OBS_CLIP,
            height_scan=dict(shape=list(scan.SCAN_SHAPE), spacing=scan.SCAN_SPACING,
                             order="x-major (index ix * ny + iy), x rear to front, y right to "
                                   "left, in the base's yaw frame, centred on the base",
                             points=np.round(scan.scan_offsets(), 6).tolist(),
                             clip=list(navigation.SCAN_CLIP))),
        "network": dict(activation=config.ppo.activation,
                        hidden_sizes=list(config.ppo.policy_hidden_sizes),
                        normalizer="(obs - obs_mean) / obs_std",
                        output="the mean of the Gaussian policy (deterministic action)"),
        "action": dict(size=anymal_d.NUM_JOINTS, joint_names=list(anymal_d.JOINT_NAMES),
                       default_pose=anymal_d.DEFAULT_JOINT_POS.tolist(),
                       scale=env.control.action_scale, clip=env.control.action_clip,
                       target="default_pose + scale * clip(action, -clip, clip)",
                       kp=env.control.kp, kd=env.control.kd,
                       control_dt=env.sim.timestep * env.sim.decimation,
                       physics_dt=env.sim.timestep,
                       drive=dict(effort_limit=anymal_d.EFFORT_LIMIT,
                                  saturation_effort=anymal_d.SATURATION_EFFORT,
                                  velocity_limit=anymal_d.VELOCITY_LIMIT,
                                  torque="clip(kp * (target - q) - kd * qd) to the torque-speed "
                                         "line through saturation_effort at rest and 0 at "
                                         "velocity_limit, and to +-effort_limit")),
        "files": dict(weights="policy.npz", stablehlo="policy.stablehlo"),
    }


def export(ckpt_dir: str, out: pathlib.Path) -> dict:
    """Writes `FILES` for the latest checkpoint under `ckpt_dir` into `out`; returns the spec."""
    import evaluate  # the checkpoint loader; imported here so that numpy_policy needs no env

    out = pathlib.Path(out)
    clashes = [name for name in FILES if (out / name).exists()]
    if clashes:
        raise FileExistsError(f"{out} already holds {', '.join(clashes)}: give another --out "
                              "(an export is never overwritten)")
    config, trainer, training = evaluate.load_training(ckpt_dir)
    step, meta = checkpoint.read_meta(ckpt_dir)
    spec = policy_spec(config, meta, step, ckpt_dir)
    layers = actor_layers(training.policy_params)
    weights = {"obs_mean": np.asarray(training.normalizer.mean, np.float32),
               "obs_std": np.asarray(training.normalizer.std, np.float32)}
    for i, (kernel, bias) in enumerate(layers):
        weights[f"layer{i}_kernel"], weights[f"layer{i}_bias"] = kernel, bias

    policy = trainer.policy(training, deterministic=True)
    batch = jax.export.symbolic_shape("batch")[0]
    exported = jax.export.export(jax.jit(lambda obs: policy(obs, None)))(
        jax.ShapeDtypeStruct((batch, meta["observation_size"]), jnp.float32))

    serialized = exported.serialize()  # everything is ready before the first file is written
    out.mkdir(parents=True, exist_ok=True)
    np.savez(out / "policy.npz", **weights)
    (out / "policy.json").write_text(json.dumps(spec, indent=2))
    (out / "policy.stablehlo").write_bytes(serialized)
    return spec


def numpy_policy(directory: str | pathlib.Path):
    """obs [..., O] -> action [..., A]: an export's policy in NumPy alone, from its two files."""
    directory = pathlib.Path(directory)
    spec = json.loads((directory / "policy.json").read_text())
    if spec.get("format") != FORMAT:
        raise ValueError(f"{directory / 'policy.json'} has format {spec.get('format')!r}, "
                         f"this code reads {FORMAT!r}")
    with np.load(directory / "policy.npz") as data:
        weights = dict(data)
    activation = NUMPY_ACTIVATIONS[spec["network"]["activation"]]
    num_layers = len(spec["network"]["hidden_sizes"]) + 1

    def act(obs):
        x = (np.asarray(obs, np.float32) - weights["obs_mean"]) / weights["obs_std"]
        for i in range(num_layers):
            x = x @ weights[f"layer{i}_kernel"] + weights[f"layer{i}_bias"]
            if i < num_layers - 1:
                x = activation(x)
        return x
    return act


def stablehlo_policy(directory: str | pathlib.Path):
    """obs [B, O] -> action [B, A]: an export's serialized StableHLO function, run by JAX."""
    exported = jax.export.deserialize(bytearray((pathlib.Path(directory) / "policy.stablehlo")
                                                .read_bytes()))
    return exported.call


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ckpt", required=True, help="a run's checkpoint directory")
    parser.add_argument("--out", type=pathlib.Path, required=True,
                        help="the directory for the exported files (none of them may exist yet)")
    args = parser.parse_args(argv)
    spec = export(args.ckpt, args.out)
    print(f"exported iteration {spec['source']['iteration']} of {args.ckpt} to {args.out}: "
          + ", ".join(FILES))
    return spec


if __name__ == "__main__":
    main()
