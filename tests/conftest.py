"""Shared fixtures: models are compiled once per test process (per pytest-xdist worker) to keep
the CPU suite fast.

The suite sees two (fake) CPU devices, so every run of the run scripts here trains data-parallel
(they use every visible device by default); the trainer alone uses one unless given a mesh.
"""

from __future__ import annotations

import os
import pathlib
import sys

# Before JAX starts: nothing imports it ahead of this file.
FAKE_DEVICES = 2
if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                               f" --xla_force_host_platform_device_count={FAKE_DEVICES}").strip()
# The suite is compile-bound (small envs, few steps): XLA's LLVM optimisation passes cost more
# than they save here (the full suite 38 -> 30 min on 2 cores, results/suite_time_cpu.md). Kept
# off where a user set their own optimisation level.
if "xla_backend_optimization_level" not in os.environ["XLA_FLAGS"]:
    os.environ["XLA_FLAGS"] += (" --xla_backend_optimization_level=0"
                                " --xla_llvm_disable_expensive_passes=true")

# JAX's persistent compilation cache, shared by this process and the run scripts' subprocesses:
# several tests build the same env or trainer again (a resume, a second run of a script), and on
# 2 cores compiling them again, not running them, is what takes the time.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    import atexit
    import shutil
    import tempfile

    os.environ["JAX_COMPILATION_CACHE_DIR"] = tempfile.mkdtemp(prefix="jax-compilation-cache-")
    atexit.register(shutil.rmtree, os.environ["JAX_COMPILATION_CACHE_DIR"], ignore_errors=True)

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "tests" / "data"


def load_script(name: str):
    """The module of `scripts/NAME.py` (the scripts are not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# The two slowest files (a tiny generalist trained, resumed and finetuned; every evaluation mode
# compiled and a clip rendered): with pytest-xdist's `--dist loadfile` and no reordering by test
# count (pyproject.toml) each goes to its own worker first, and the other files fill in behind.
SLOWEST_FIRST = ("test_runner.py", "test_evaluate.py")


def pytest_collection_modifyitems(items):
    def rank(item):
        name = item.path.name
        return SLOWEST_FIRST.index(name) if name in SLOWEST_FIRST else len(SLOWEST_FIRST)
    items.sort(key=rank)  # stable: the other files keep their order


@pytest.fixture(scope="session")
def platform_model():
    """The robot on a 4 m Stones-Everywhere heightfield tile; it spawns on the flat platform."""
    from envs.model import build_model
    from terrains.grid import build_grid

    return build_model(build_grid("stones_everywhere", levels=(0,), num_variants=1, tile_size=4.0))


def _quiet(config):
    """No observation noise and no randomization: runs that tests can compare exactly."""
    config.noise.enabled = False
    for name in ("added_mass", "friction", "motor_strength", "com_bias", "scan_drift", "push"):
        config.randomize[name].enabled = False
    return config


@pytest.fixture(scope="session")
def stones_env():
    """Stones-Everywhere on two 4 m tiles (levels 0 and 9), short episodes."""
    import envs

    config = envs.default_config("navigation")
    config.terrain.update(levels=(0, 9), num_variants=1, tile_size=4.0)
    config.task.episode_length = (1.0, 1.4)
    config.task.target_distance = (0.5, 1.5)
    return envs.make("navigation", config)


@pytest.fixture(scope="session")
def flat_env():
    """One flat tile, no noise or randomization, 5 s episodes."""
    import envs

    config = _quiet(envs.default_config("navigation"))
    config.terrain.update(name="flat", tile_size=4.0)
    config.task.episode_length = (5.0, 5.0)
    config.task.target_distance = (1.0, 1.0)
    return envs.make("navigation", config)


def jit_committed(fn):
    """`jax.jit(fn)` whose arguments are first committed to the default device, each leaf with a
    strong type.

    A state built by eager ops (an unjitted reset, a test's `.at[].set` or `jnp.full(..., 10.0)`
    edit) mixes committed and uncommitted arrays, and its edits are weakly typed where the env's own
    states never are; jit compiles anew for every such mix it sees (on 2 cores: the flat env's step
    from an eager reset, 31 s again at its second call; the stones step after a weakly typed
    baseline, 42 s). A leaf whose dtype an edit changes still compiles anew."""
    import jax
    import jax.numpy as jnp

    jitted = jax.jit(fn)
    device = jax.devices()[0]

    def strong(leaf):
        return jnp.asarray(leaf, leaf.dtype) if getattr(leaf, "weak_type", False) else leaf

    return lambda *args: jitted(*jax.device_put(jax.tree.map(strong, args), device))


@pytest.fixture(scope="session")
def flat_step(flat_env):
    return jit_committed(flat_env.step)
