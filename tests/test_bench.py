"""bench.py's config overrides (the timing itself needs a GPU and is not a test), and the scripts
that take them."""

from __future__ import annotations

import pytest

import bench
from configs import se
from tests.conftest import load_script

# `--set` arguments for a config small enough to compile bench.py's learning step in seconds.
TINY_SETS = [arg for pair in ("env.terrain.levels=(0,)", "env.terrain.num_variants=1",
                              "env.terrain.tile_size=4.0", "ppo.unroll_length=4",
                              "ppo.policy_hidden_sizes=(16,)", "ppo.value_hidden_sizes=(16,)")
             for arg in ("--set", pair)]


def test_overrides_set_values_and_refuse_unknown_keys_and_wrong_types():
    config = bench.apply_overrides(se.get_config(), ["env.sim.iterations=2", "ppo.num_epochs=3",
                                                      "env.sim.impratio=1"])
    assert config.env.sim.iterations == 2 and config.ppo.num_epochs == 3
    assert config.env.sim.impratio == 1.0 and isinstance(config.env.sim.impratio, float)
    with pytest.raises(ValueError, match="no key 'env.sim.iteration'"):
        bench.apply_overrides(se.get_config(), ["env.sim.iteration=2"])
    with pytest.raises(ValueError, match="env.sim.iterations"):
        bench.apply_overrides(se.get_config(), ["env.sim.iterations=fast"])
    with pytest.raises(ValueError, match="KEY=VALUE"):
        bench.apply_overrides(se.get_config(), ["env.sim.iterations"])


def test_a_mistyped_variant_stops_before_anything_is_built(capsys, tmp_path):
    out = tmp_path / "v.json"
    with pytest.raises(SystemExit):
        bench.main(["--envs", "4", "--variants", "env.sim.iterations=3",
                    "env.sim.iterations=2,env.sim.ls_iteration=4", "--out", str(out)])
    assert "no key 'env.sim.ls_iteration'" in capsys.readouterr().err
    assert not out.exists()


def test_the_learning_step_times_on_a_random_rollout_of_the_iterations_shape():
    from tests.test_agents import _toy_config
    from tests.toy_env import PointNavigation

    config = _toy_config()
    row = bench.bench_learn(PointNavigation(), config, num_envs=16)
    samples = 16 * config.ppo.unroll_length
    assert row["learn_seconds_per_iteration"] > 0
    assert row["learn_samples_per_s"] == pytest.approx(samples / row["learn_seconds_per_iteration"])


def test_learn_variants_write_one_row_per_variant_with_the_rate_over_the_first(tmp_path):
    import json

    out = tmp_path / "learn.json"
    bench.main(["--envs", "8", "--learn", "--variants", "ppo.compute_dtype=bfloat16",
                "--out", str(out)] + TINY_SETS)
    rows = json.loads(out.read_text())["results"]
    assert [r["variant"] for r in rows] == [[], ["ppo.compute_dtype=bfloat16"]]
    assert all(r["num_envs"] == 8 and r["learn_samples_per_s"] > 0 for r in rows)
    assert rows[0]["over_first"] == 1.0


def test_the_profile_of_the_learning_step_lists_its_ops(tmp_path, capsys):
    import json

    out = tmp_path / "profile.json"
    bench.main(["--envs", "8", "--learn", "--profile", "--out", str(out)]
               + TINY_SETS)
    report = json.loads(out.read_text())
    assert report["part"] == "learn" and report["num_envs"] == 8 and report["call_seconds"] > 0
    first = report["timelines"][0]
    assert first["thread"] != "python" and first["busy_seconds"] > 0
    assert sum(op["seconds"] for op in first["top"]) <= first["busy_seconds"] * 1.001
    assert any(op["kind"] != "other" for op in first["top"])
    assert "learn at 8 envs" in capsys.readouterr().out
    # The raw trace is kept beside the JSON and gives the same summary again.
    import gzip
    assert report["trace"] == "profile.trace.json.gz"
    with gzip.open(tmp_path / report["trace"]) as f:
        trace = json.load(f)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    again = bench.summarize_trace(events)[0]
    assert (again["busy_seconds"], again["events"]) == (first["busy_seconds"], first["events"])
    assert all(seconds >= 0 for seconds in again["summed_seconds_by_kind"].values())


def test_memory_check_reads_the_compiled_iteration_and_evaluation(tmp_path):
    import json

    memory_check = load_script("memory_check")
    out = tmp_path / "memory.json"
    result = memory_check.main(["--variants", "tiny", "--envs", "8", "--eval-robots", "4",
                                "--out", str(out)])
    assert json.loads(out.read_text()) == result
    # An iteration holds every robot's rollout and the learning step's augmented batches; the
    # evaluation's scan carries only the robots' states.
    assert result["iteration"]["temp_gb"] > result["evaluation"]["temp_gb"] > 0


def test_standing_check_refuses_a_cone_override_before_building_anything():
    standing_check = load_script("standing_check")
    with pytest.raises(ValueError, match="--cones"):
        standing_check.standing("elliptic", [1.0], 1, 0.1, overrides=["sim.cone=pyramidal"])


def test_trace_summary_counts_self_time_and_puts_the_devices_streams_first():
    meta = lambda ph_name, pid, tid, name: dict(ph="M", name=ph_name, pid=pid, tid=tid,
                                                args=dict(name=name))
    op = lambda pid, tid, name, ts, dur: dict(ph="X", pid=pid, tid=tid, name=name, ts=ts, dur=dur)
    events = [meta("process_name", 1, 0, "/host:CPU"), meta("thread_name", 1, 7, "python"),
              meta("thread_name", 1, 8, "worker"),
              meta("process_name", 2, 0, "/device:GPU:0"), meta("thread_name", 2, 3, "Stream #13"),
              op(1, 7, "block_until_ready", 0, 9_000_000),
              # A wrapper holding two ops: its own time is what they leave.
              op(1, 8, "Execute", 0, 1_000_000), op(1, 8, "loop_fusion", 100_000, 300_000),
              op(1, 8, "copy.1", 500_000, 200_000),
              op(2, 3, "sm90_xmma_gemm_tf32", 0, 400_000),
              op(2, 3, "sm90_xmma_gemm_tf32", 500_000, 400_000),
              op(2, 3, "input_reduce_fusion", 950_000, 50_000),
              # Kernels that overlap without nesting share the overlap: no negative own time.
              op(2, 3, "loop_select_fusion", 2_000_000, 100_000),
              op(2, 3, "input_reduce_fusion", 2_090_000, 60_000)]
    device, host, python = bench.summarize_trace(events)
    assert (device["process"], host["thread"], python["thread"]) == (
        "/device:GPU:0", "worker", "python")
    assert device["busy_seconds"] == pytest.approx(1.0)
    assert device["top"][0] == dict(name="sm90_xmma_gemm_tf32", kind="matmul",
                                    seconds=pytest.approx(0.8), count=2,
                                    share_of_busy=pytest.approx(0.8))
    assert device["summed_seconds_by_kind"] == {"matmul": pytest.approx(0.8),
                                                "reduce": pytest.approx(0.11),
                                                "fusion": pytest.approx(0.09)}
    assert host["busy_seconds"] == pytest.approx(1.0)
    own = {row["name"]: row["seconds"] for row in host["top"]}
    assert own == {"Execute": pytest.approx(0.5), "loop_fusion": pytest.approx(0.3),
                   "copy.1": pytest.approx(0.2)}


def test_action_noise_gives_the_physics_bench_gaussian_actions_and_zeros_at_none():
    from tests.toy_env import PointNavigation

    env = PointNavigation()
    assert not bench._actions(env, 4, 3, 0.0, seed=0).any()
    noisy = bench._actions(env, 256, 8, 0.5, seed=0)
    assert noisy.shape == (8, 256, env.action_size)
    assert float(noisy.mean()) == pytest.approx(0.0, abs=0.02)
    assert float(noisy.std()) == pytest.approx(0.5, rel=0.05)


def test_a_run_cut_short_while_timing_training_keeps_the_physics_figures(tmp_path, monkeypatch):
    import json

    out = tmp_path / "train.json"
    row = {"physics_steps_per_s": 2.0, "env_steps_per_s": 1.0, "env_over_physics_time": 2.0}
    monkeypatch.setattr(bench, "bench_env", lambda *args, **kwargs: dict(row))

    def cut_short(*args, **kwargs):  # a `timeout` ending the run while (c) compiles
        raise KeyboardInterrupt

    monkeypatch.setattr(bench, "bench_train", cut_short)
    with pytest.raises(KeyboardInterrupt):
        bench.main(["--envs", "8", "16", "--train", "--out", str(out)] + TINY_SETS)
    assert json.loads(out.read_text())["results"] == [row]
