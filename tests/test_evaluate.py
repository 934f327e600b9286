"""evaluate.py and render.py on a tiny generalist's checkpoint: every evaluation mode, a clip, and
the render helpers. The checkpoint is initialised, not trained (training is test_runner.py's), so
this file needs no compiled training step and runs beside test_runner.py on another worker."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import jax
import pytest

import envs
import evaluate
from agents import checkpoint, runner
from agents.ppo import Trainer
from configs import se
from terrains import tiles
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def untrained_generalist(tmp_path_factory):
    """A run folder whose `checkpoints` hold the tiny generalist at iteration 0, as a run saves it."""
    workdir = tmp_path_factory.mktemp("untrained_generalist")
    config = se.get_config("tiny")
    env = envs.make(config.env_name, config.env)
    meta = checkpoint.meta_of(config, env.observation_size, env.action_size)
    state = Trainer(env, config).init(jax.random.PRNGKey(0))
    saved = runner.checkpoint_template(state, meta)  # the curriculum: every env on band 0
    checkpoint.save(checkpoint.manager(workdir / "checkpoints"), 0, saved, dict(meta, env_steps=0),
                    wait=True)
    return workdir


def test_evaluate_and_render_a_tiny_checkpoint(untrained_generalist, tmp_path):
    generalist = untrained_generalist
    result = evaluate.main(["--ckpt", str(generalist / "checkpoints"), "--levels", "0,9",
                            "--distance", "1.0", "--trials", "4", "--terrains", "2",
                            "--out", str(tmp_path)])
    assert set(result["success_by_level"]) == {"0", "9"}
    assert result["settings"]["checkpoint_steps"] == {generalist.name: 0}
    # Every success also arrived (a robot that ends within the radius was there at some step).
    assert set(result["arrived_by_level"]) == {"0", "9"}
    assert all(result["arrived_by_level"][k] >= v for k, v in result["success_by_level"].items())
    assert result["settings"]["complete"] is True
    assert all(0.0 <= v <= 1.0 for v in result["success_by_level"].values())
    assert (tmp_path / "success_vs_level_stones_everywhere_1m.png").stat().st_size > 5000
    # Several checkpoints of one run's test: one compile, one curve each, labels kept apart.
    compiled = evaluate.compilations
    result = evaluate.main(["--ckpt", str(generalist / "checkpoints"), str(generalist / "checkpoints"),
                            "--levels", "0,9", "--distance", "1.0", "--trials", "4",
                            "--terrains", "2", "--out", str(tmp_path), "--name", "two"])
    assert evaluate.compilations == compiled  # the same test as above, already compiled
    first, second = result["success_by_level"].values()
    assert list(result["success_by_level"]) == [f"{generalist.name}@0", f"{generalist.name}@0-2"]
    assert first == second == {"0": first["0"], "9": first["9"]}
    # Success vs distance on one level (the paper's Fig. 8): one key per distance, its own plot,
    # one compile for the sweep. The untrained policy stands where it spawned: every target at 0 m
    # is reached, none at 1 m.
    with pytest.raises(SystemExit, match="2"):
        evaluate.main(["--ckpt", str(generalist / "checkpoints"), "--distances", "1,-1"])
    compiled = evaluate.compilations
    result = evaluate.main(["--ckpt", str(generalist / "checkpoints"), "--level", "0",
                            "--distances", "0,1", "--trials", "4", "--terrains", "1",
                            "--out", str(tmp_path)])
    assert evaluate.compilations - compiled == 1
    assert result["success_by_distance"] == {"0.0": 1.0, "1.0": 0.0}
    assert "arrived_by_level" not in result
    assert result["settings"]["distances"] == "0,1"
    assert (tmp_path / "success_vs_distance_stones_everywhere_level0.png").stat().st_size > 5000
    # A test at 0 m draws no direction to move the targets along: they stay at the spawn, and
    # the standing policy reaches every one, as at the sweep's 0 m.
    result = evaluate.main(["--ckpt", str(generalist / "checkpoints"), "--levels", "0",
                            "--distance", "0", "--trials", "4", "--terrains", "1",
                            "--out", str(tmp_path)])
    assert result["success_by_level"] == {"0": 1.0} == result["arrived_by_level"]
    # The transfer matrix: every policy on each terrain's own test (its tiny config's, for short
    # episodes here), one compile per terrain.
    with pytest.raises(SystemExit):  # the variants set up the transfer tests only
        evaluate.main(["--ckpt", str(generalist / "checkpoints"), "--variants", "tiny"])
    with pytest.raises(SystemExit, match="2"):  # a mistyped variant, before anything is loaded
        evaluate.main(["--transfer", "--ckpts", "a=/nonexistent", "--variants", "tiny,fast"])
    compiled = evaluate.compilations
    result = evaluate.main(["--transfer", "--ckpts", f"a={generalist / 'checkpoints'}",
                            f"b={generalist / 'checkpoints'}", "--variants", "tiny",
                            "--distance", "1.0", "--trials", "1", "--terrains", "1",
                            "--out", str(tmp_path)])
    assert evaluate.compilations - compiled == len(tiles.TERRAIN_TYPES)
    assert (result["settings"]["distance"], result["settings"]["variants"]) == (1.0, "tiny")
    assert result["settings"]["checkpoint_steps"] == {"a": 0, "b": 0}
    matrix = result["transfer_matrix"]
    assert list(matrix) == ["a", "b"] and matrix["a"] == matrix["b"]
    assert set(matrix["a"]) == set(tiles.TERRAIN_TYPES)
    assert all(-1 <= v < tiles.NUM_LEVELS for v in matrix["a"].values())
    assert set(result["arrived_by_level"]["a"]) == set(tiles.TERRAIN_TYPES)
    assert (tmp_path / "transfer.png").stat().st_size > 5000
    result = evaluate.main(["--ckpt", str(generalist / "checkpoints"), "--waypoints", "--level", "0",
                            "--count", "3", "--radius", "0.5", "--segment-time", "0.4",
                            "--trials", "4", "--terrains", "1", "--out", str(tmp_path)])
    summary = result["waypoints"]
    assert all(0.0 <= summary[k] <= 1.0 for k in ("waypoints_reached", "courses_completed", "fell"))
    assert (tmp_path / "waypoints_stones_everywhere_level0.png").stat().st_size > 5000
    # Pushes on the distance sweep's env (level 0, 1 m, one tile) and as many robots: its compile
    # serves them too. Unpushed, the standing policy stays up; 1000 N on each foot topples it.
    compiled = evaluate.compilations
    result = evaluate.main(["--ckpt", str(generalist / "checkpoints"), "--push", "--level", "0",
                            "--distance", "1.0", "--forces", "0,1000", "--trials", "4",
                            "--terrains", "1", "--out", str(tmp_path)])
    assert evaluate.compilations == compiled
    assert set(result["success_by_force"]) == {"0", "1000"}
    assert result["fell_by_force"] == {"0": 0.0, "1000": 1.0}
    assert (tmp_path / "push_recovery_stones_everywhere_level0.png").stat().st_size > 5000
    # Rendering runs as its own process, as a user runs it.
    out = tmp_path / "clip.gif"
    result = subprocess.run(
        [sys.executable, "render.py", "--ckpt", str(generalist / "checkpoints"), "--level", "9",
         "--distance", "1.0", "--width", "96", "--height", "64", "--every", "10", "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
        env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "osmesa")))
    assert result.returncode == 0, result.stderr[-2000:]
    assert out.read_bytes()[:6] == b"GIF89a" and "frames" in result.stdout


def test_checkpoints_of_one_name_are_told_apart_by_their_iteration():
    def actor(label, step):
        return evaluate.Actor(config=None, act=None, params=None, label=label, step=step)
    labels = [a.label for a in evaluate._distinct_labels(
        [actor("s2", 1346), actor("s2", 1539), actor("bb", 1400), actor("s2", 1539)])]
    assert labels == ["s2@1346", "s2@1539", "bb", "s2@1539-2"]


def test_the_plot_names_a_run_s_checkpoints_folder_by_its_run():
    assert evaluate.policy_label("/tmp/rnd50cpu/checkpoints") == "rnd50cpu"
    assert evaluate.policy_label("/tmp/rnd50cpu/checkpoints/") == "rnd50cpu"
    assert evaluate.policy_label("checkpoints/generalist") == "generalist"


def test_a_stopped_transfer_matrix_keeps_the_cells_it_finished(untrained_generalist, tmp_path,
                                                               monkeypatch):
    """A time limit that stops the matrix midway leaves a JSON of the cells done so far, marked
    incomplete (the test itself is faked: this checks the bookkeeping, not the episodes)."""
    cells = []

    def two_cells_then_stop(actor, test_config, terrain, levels, *unused):
        if len(cells) == 2:
            raise KeyboardInterrupt  # as `timeout` stops a run
        cells.append(terrain)
        success = {level: 1.0 if level <= len(cells) else 0.0 for level in levels}
        return {"success": success, "arrived": success}

    monkeypatch.setattr(evaluate, "level_outcomes", two_cells_then_stop)
    ckpt = untrained_generalist / "checkpoints"
    with pytest.raises(KeyboardInterrupt):
        evaluate.main(["--transfer", "--ckpts", f"a={ckpt}", f"b={ckpt}", "--variants", "tiny",
                       "--out", str(tmp_path), "--name", "stopped"])
    saved = json.loads((tmp_path / "stopped.json").read_text())
    first = tiles.TERRAIN_TYPES[0]
    assert saved["transfer_matrix"] == {"a": {first: 1}, "b": {first: 2}}
    assert saved["settings"]["complete"] is False
    assert saved["settings"]["checkpoint_steps"] == {"a": 0, "b": 0}
    assert not (tmp_path / "stopped.png").exists() and not (tmp_path / "stopped.json.tmp").exists()


def test_a_transfer_cell_gives_the_value_or_the_level_crossed_most_often():
    assert evaluate.transfer_cell(3, {0: 0.9, 1: 0.85, 2: 0.8, 3: 0.8, 4: 0.1}) == "3/9"
    # Short of 80 % on level 0: the best level, the lower one on a tie.
    assert evaluate.transfer_cell(-1, {0: 0.2, 1: 0.45, 2: 0.5, 3: 0.5}) == "<0\nbest L2: 0.50"
    assert evaluate.transfer_cell(-1, {0: 0.0, 1: 0.0}) == "<0\nbest L0: 0.00"


def test_target_markers_set_every_field_of_their_scene_slots():
    import mujoco
    import numpy as np

    import render

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><asset><texture name='t' type='2d' builtin='checker' width='8' height='8'/>"
        "<material name='m' texture='t'/></asset>"
        "<worldbody><geom type='box' size='.1 .1 .1' material='m'/></worldbody></mujoco>")
    scene = mujoco.MjvScene(model, maxgeom=3)
    for geom in scene.geoms:  # what a fresh scene's memory may hold: a stale material id
        geom.matid, geom.dataid, geom.objid, geom.segid, geom.texcoord = 10**6, 10**6, 7, 7, 1
    render._add_target(scene, np.array([1.0, 2.0]), np.pi / 2, (0.1, 0.9, 0.2, 0.8))
    assert scene.ngeom == 2
    sphere, arrow = scene.geoms[0], scene.geoms[1]
    assert sphere.type == mujoco.mjtGeom.mjGEOM_SPHERE and arrow.type == mujoco.mjtGeom.mjGEOM_ARROW
    for geom in (sphere, arrow):
        assert (geom.matid, geom.dataid, geom.objid, geom.segid, geom.texcoord) == (-1, -1, -1, -1, 0)
        assert geom.category == mujoco.mjtCatBit.mjCAT_DECOR
        np.testing.assert_allclose(geom.rgba, (0.1, 0.9, 0.2, 0.8), rtol=1e-6)
    np.testing.assert_allclose(sphere.pos, (1.0, 2.0, 0.05))
    np.testing.assert_allclose(sphere.size, (0.08, 0.08, 0.08), rtol=1e-6)  # round, not flattened
    np.testing.assert_allclose(arrow.mat.reshape(3, 3)[:, 2], (0.0, 1.0, 0.0), atol=1e-6)  # along +y
    render._add_target(scene, np.zeros(2), 0.0, (1, 1, 1, 1))  # no room for two more: drawn no more
    assert scene.ngeom == 2


def test_a_course_clip_ends_at_the_fall_or_the_last_waypoint():
    import numpy as np

    import render

    qpos = np.arange(6, dtype=float)[:, None, None] * np.ones((1, 1, 19))
    waypoint = np.array([0, 0, 1, 1, 2, 2])[:, None]
    fell_at_3 = np.array([1, 1, 1, 0, 0, 0], bool)[:, None]
    frames, current = render.course_frames({"qpos": qpos, "waypoint": waypoint,
                                            "alive": fell_at_3}, count=3)
    # The fall's step (3) already holds the auto-reset's new episode: the clip ends before it.
    assert frames[:, 0].tolist() == [0, 1, 2] and current.tolist() == [0, 0, 1]
    done_at_4 = {"qpos": qpos, "waypoint": waypoint, "alive": np.ones((6, 1), bool)}
    frames, current = render.course_frames(done_at_4, count=2)
    assert frames[:, 0].tolist() == [0, 1, 2, 3, 4] and current.tolist() == [0, 0, 1, 1, 1]
    frames, _ = render.course_frames(done_at_4, count=3)
    assert len(frames) == 6  # still walking at the end of the trace: all of it
