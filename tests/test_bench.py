"""bench.py's config overrides (the timing itself needs a GPU and is not a test), and the scripts
that take them."""

from __future__ import annotations

import pytest

import bench
from configs import se
from tests.conftest import load_script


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
    tiny = ["env.terrain.levels=(0,)", "env.terrain.num_variants=1", "env.terrain.tile_size=4.0",
            "ppo.unroll_length=4", "ppo.policy_hidden_sizes=(16,)", "ppo.value_hidden_sizes=(16,)"]
    bench.main(["--envs", "8", "--learn", "--variants", "ppo.matmul_precision=bfloat16",
                "--out", str(out)] + [arg for pair in tiny for arg in ("--set", pair)])
    rows = json.loads(out.read_text())["results"]
    assert [r["variant"] for r in rows] == [[], ["ppo.matmul_precision=bfloat16"]]
    assert all(r["num_envs"] == 8 and r["learn_samples_per_s"] > 0 for r in rows)
    assert rows[0]["over_first"] == 1.0


def test_standing_check_refuses_a_cone_override_before_building_anything():
    standing_check = load_script("standing_check")
    with pytest.raises(ValueError, match="--cones"):
        standing_check.standing("elliptic", [1.0], 1, 0.1, overrides=["sim.cone=pyramidal"])
