"""Data parallelism: the envs split over the devices of a 1-D mesh, one set of parameters.

The trainer's iteration is one program for any number of devices (`jax.jit` with shardings):
  - the rollout runs under `jax.shard_map`, each device stepping its own slice of the envs with no
    communication (MJX's solver loops stay local instead of synchronising across devices);
  - everything after it (normalizer statistics, GAE, advantage normalization, the shuffled
    minibatches and their gradients) is written for the global batch, and XLA partitions it over
    the envs axis, averaging gradients across devices.
So a run on N devices computes what one device computes on the same global batch (up to the order
of floating-point sums), which `tests/test_parallel.py` checks on fake CPU devices.

Several hosts: `initialize_distributed` (before any JAX computation) joins the processes through
`jax.distributed`; the mesh then spans every process's devices.
"""

from __future__ import annotations

import jax
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec
from ml_collections import config_dict

AXIS = "envs"
REPLICATED = PartitionSpec()
ENVS = PartitionSpec(AXIS)  # [envs, ...] split over the devices
ENVS_AFTER_TIME = PartitionSpec(None, AXIS)  # [time, envs, ...]


def default_config() -> config_dict.ConfigDict:
    return config_dict.ConfigDict(dict(
        num_devices=0,  # devices to train on; 0: every visible one
        # Several hosts (one process each, all started alike): leave all three unset where JAX
        # detects the cluster itself (Slurm, Open MPI).
        distributed=False, coordinator_address="", num_processes=0, process_id=-1,
    ))


def initialize_distributed(config: config_dict.ConfigDict) -> None:
    """Joins this process to a multi-host run when `config.distributed` is set; else does nothing."""
    if not config.distributed:
        return
    explicit = dict(coordinator_address=config.coordinator_address or None,
                    num_processes=config.num_processes or None,
                    process_id=config.process_id if config.process_id >= 0 else None)
    jax.distributed.initialize(**explicit)


def make_mesh(num_devices: int = 1) -> Mesh:
    """A 1-D mesh over the first `num_devices` devices (0: all of them, over every process)."""
    devices = jax.devices()
    if num_devices < 0 or num_devices > len(devices):
        raise ValueError(f"num_devices = {num_devices}, but {len(devices)} device(s) are visible "
                         f"({devices[0].platform}); use 0 for all of them")
    chosen = devices if num_devices == 0 else devices[:num_devices]
    return Mesh(np.asarray(chosen), (AXIS,))


def replicated(mesh: Mesh) -> NamedSharding:
    return NamedSharding(mesh, REPLICATED)


def split_envs(mesh: Mesh, axis: int = 0) -> NamedSharding:
    """Arrays whose axis `axis` is the envs axis, split over the mesh."""
    return NamedSharding(mesh, PartitionSpec(*([None] * axis), AXIS))


def place(tree, sharding: NamedSharding):
    """`tree`'s arrays laid out by `sharding`; other leaves (Python scalars) stay as they are.
    Across hosts each process passes the same values."""
    def put(x):
        if isinstance(x, jax.Array) and x.sharding == sharding:
            return x
        if isinstance(x, (jax.Array, np.ndarray)):
            return jax.device_put(np.asarray(x) if jax.process_count() > 1 else x, sharding)
        return x
    return jax.tree_util.tree_map(put, tree)


def to_host(tree):
    """A NumPy copy of a (possibly multi-host) pytree, whole on every process."""
    if jax.process_count() == 1:
        return jax.device_get(tree)
    return multihost_utils.process_allgather(tree, tiled=True)
