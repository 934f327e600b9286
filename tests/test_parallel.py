"""Data-parallel training on fake CPU devices equals the single-device run on the same global batch.

The check runs in a subprocess: the fake devices (`--xla_force_host_platform_device_count`) must
be set before JAX starts, and this test process has started it with conftest's two. The run
scripts' data-parallel path with the MJX env (train, checkpoint, resume, finetune) is covered by
`test_runner.py`, which trains on those two devices.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

from tests.conftest import ROOT

NUM_FAKE_DEVICES = 4


def _run_in_subprocess(function: str, *args: str) -> dict:
    flags = re.sub(r"--xla_force_host_platform_device_count=\d+", "", os.environ.get("XLA_FLAGS", ""))
    env = dict(os.environ, JAX_PLATFORMS="cpu",
               XLA_FLAGS=f"{flags} --xla_force_host_platform_device_count={NUM_FAKE_DEVICES}")
    code = ("import json, sys; from tests import test_parallel as t; "
            f"print(json.dumps(t.{function}(*sys.argv[1:])))")
    result = subprocess.run([sys.executable, "-c", code, *args], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def toy_runs_on_one_and_four_devices() -> dict:
    """Three iterations of the toy task on a 1-device and a 4-device mesh, same seeds."""
    import jax
    import numpy as np

    from agents import parallel, ppo
    from tests.test_agents import _toy_config
    from tests.toy_env import PointNavigation

    assert jax.device_count() == NUM_FAKE_DEVICES

    # Curiosity at the toy's dt (0.1), its scale before the reward went per step. At 1.0 it
    # outweighs the toy's reward, and under the suite's unoptimised XLA the sum-order differences
    # grow to 7e-3 of the actor's output bias in three iterations, past this test's tolerance
    # (2e-5 with XLA's optimisations on: numerical, not a sharding difference).
    config = _toy_config()
    config.rnd.reward_weight = PointNavigation.dt

    def run(num_devices):
        trainer = ppo.Trainer(PointNavigation(), config, parallel.make_mesh(num_devices))
        state = trainer.place(trainer.init(jax.random.PRNGKey(0)))
        env_state = trainer.reset_envs(jax.random.PRNGKey(1))
        for i in range(3):
            state, env_state, metrics = trainer.iteration(state, env_state, jax.random.PRNGKey(2 + i))
        std = state.policy_params["params"]["std_param"]["value"]
        devices = {len(env_state.obs.sharding.device_set), len(std.sharding.device_set)}
        return state, env_state, metrics, devices

    one, four = run(1), run(NUM_FAKE_DEVICES)

    def differences(tree_one, tree_four):
        return [float(np.max(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)),
                             initial=0.0))
                for a, b in zip(jax.tree_util.tree_leaves(tree_one),
                                jax.tree_util.tree_leaves(tree_four))]

    state_one, state_four = (one[0], one[1].obs), (four[0], four[1].obs)
    scales = [float(np.max(np.abs(np.asarray(a, np.float64)), initial=0.0))
              for a in jax.tree_util.tree_leaves(state_one)]
    state_differences = differences(state_one, state_four)
    return {"devices": [sorted(one[3]), sorted(four[3])],
            "max_difference": max(state_differences),
            "max_relative": max(d / max(s, 1e-3) for d, s in zip(state_differences, scales)),
            # Loss means such as the policy loss (about 0) cancel: compared absolutely.
            "metrics_max_difference": max(differences(one[2], four[2])),
            "iterations": int(four[0].iteration), "policy_moved": float(np.max(np.abs(
                np.asarray(four[0].policy_params["params"]["std_param"]["value"]) - 1.0)))}


def test_four_devices_give_the_single_device_result():
    result = _run_in_subprocess("toy_runs_on_one_and_four_devices")
    assert result["devices"] == [[1], [NUM_FAKE_DEVICES]]
    assert result["iterations"] == 3 and result["policy_moved"] > 1e-3  # it did learn something
    # Only the order of floating-point sums differs.
    assert result["max_relative"] < 1e-4, result
    assert result["metrics_max_difference"] < 1e-3, result

