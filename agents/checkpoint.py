"""Orbax checkpoints of the whole training state, with the config they were trained with.

A checkpoint directory holds numbered steps (`<workdir>/checkpoints/<iteration>/`), each with the
`TrainingState` pytree and a JSON `meta` item: the config, the observation and action sizes and the
network sizes, so that a restore can say what differs before it touches any array. Orbax writes each
step to a temporary directory and renames it when complete, so an interrupted save never leaves a
step that looks finished; older steps stay (`max_to_keep`).
"""

from __future__ import annotations

import json
import pathlib

import jax
import numpy as np
import orbax.checkpoint as ocp
from ml_collections import config_dict

from agents import networks

SHAPE_KEYS = ("observation_size", "action_size", "policy_hidden_sizes", "value_hidden_sizes")
# The training state's layout. 1 (before 2026-12-14 evening): the state also held an int32
# `env_steps` counter (dropped: it overflowed past 2.1 B env-steps).
FORMAT = 2


def meta_of(config: config_dict.ConfigDict, observation_size: int, action_size: int) -> dict:
    """The meta saved with each step. `compute_dtype` is the dtype the hidden layers ran in here,
    `ppo.compute_dtype` resolved: an "auto" config does not say which it was."""
    return {"config": json.loads(config.to_json()), "observation_size": int(observation_size),
            "action_size": int(action_size),
            "policy_hidden_sizes": list(config.ppo.policy_hidden_sizes),
            "value_hidden_sizes": list(config.ppo.value_hidden_sizes), "format": FORMAT,
            "compute_dtype": networks.resolve_compute_dtype(config.ppo.compute_dtype)}


def manager(directory: str | pathlib.Path, max_to_keep: int = 3) -> ocp.CheckpointManager:
    directory = pathlib.Path(directory).absolute()
    return ocp.CheckpointManager(
        directory, options=ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=True),
        item_names=("state", "meta"))


def save(mngr: ocp.CheckpointManager, step: int, state, meta: dict, wait: bool = False) -> None:
    mngr.save(step, args=ocp.args.Composite(state=ocp.args.StandardSave(state),
                                            meta=ocp.args.JsonSave(meta)))
    if wait:
        mngr.wait_until_finished()


def read_meta(directory: str | pathlib.Path, step: int | None = None) -> tuple[int, dict]:
    """(step, meta) of the latest (or given) step under `directory`; clear errors if none."""
    directory = pathlib.Path(directory)
    if not directory.exists():
        raise FileNotFoundError(f"no checkpoint directory {directory}")
    mngr = manager(directory)
    step = mngr.latest_step() if step is None else step
    if step is None:
        raise FileNotFoundError(f"no finished checkpoint in {directory}")
    meta = mngr.restore(step, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]
    return step, meta


def check_format(meta: dict, source: str) -> None:
    """Raises ValueError if a checkpoint's training state has another layout than this code's."""
    if meta.get("format", 1) != FORMAT:
        raise ValueError(f"checkpoint {source} has the training-state format {meta.get('format', 1)}"
                         f", this code reads format {FORMAT} (see agents/checkpoint.py:FORMAT); "
                         "restore it with the commit that wrote it")


RND_SHAPE_KEYS = ("predictor_hidden_sizes", "target_hidden_sizes", "output_size")


def rnd_differences(meta: dict, expected: dict) -> dict:
    """{key: (checkpoint's, config's)} for the RND network sizes that differ (read from the
    configs the metas hold)."""
    saved, wanted = meta["config"]["rnd"], expected["config"]["rnd"]
    return {key: (saved[key], wanted[key]) for key in RND_SHAPE_KEYS
            if list(np.atleast_1d(saved[key])) != list(np.atleast_1d(wanted[key]))}


def check_compatible(meta: dict, expected: dict, source: str,
                     fresh_predictor: bool = False) -> None:
    """Raises ValueError naming every shape-relevant difference between a checkpoint and a config
    (after `check_format`). With `fresh_predictor` the RND predictor's hidden sizes may differ
    (the caller starts a new predictor)."""
    check_format(meta, source)
    problems = [f"{key}: checkpoint has {meta.get(key)}, config needs {expected[key]}"
                for key in SHAPE_KEYS if list(np.atleast_1d(meta.get(key))) !=
                list(np.atleast_1d(expected[key]))]
    problems += [f"rnd.{key}: checkpoint has {saved}, config needs {wanted}"
                 for key, (saved, wanted) in rnd_differences(meta, expected).items()
                 if not (fresh_predictor and key == "predictor_hidden_sizes")]
    if problems:
        raise ValueError(f"checkpoint {source} does not fit this config:\n  " + "\n  ".join(problems))


def restore(directory: str | pathlib.Path, template, step: int | None = None):
    """(step, state, meta): the state restored into the structure and shapes of `template`."""
    step, meta = read_meta(directory, step)
    mngr = manager(directory)
    abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, template)
    restored = mngr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract),
                                                          meta=ocp.args.JsonRestore()))
    return step, restored["state"], meta
