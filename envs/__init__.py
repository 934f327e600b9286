"""ANYmal D environments in MJX: a registry of the task variants."""

from __future__ import annotations

from ml_collections import config_dict

ENVS = ("navigation", "velocity")


def default_config(name: str) -> config_dict.ConfigDict:
    """The default config of env `name`."""
    if name == "navigation":
        from envs import navigation
        return navigation.default_config()
    if name == "velocity":
        from envs import velocity
        return velocity.default_config()
    raise ValueError(f"unknown env {name!r}; expected one of {ENVS}")


def make(name: str, config: config_dict.ConfigDict, grid=None):
    """Builds env `name` from its config (and optionally a prebuilt terrain grid)."""
    if name == "navigation":
        from envs.navigation import NavigationEnv
        return NavigationEnv(config, grid)
    if name == "velocity":
        from envs.velocity import VelocityEnv
        return VelocityEnv(config, grid)
    raise ValueError(f"unknown env {name!r}; expected one of {ENVS}")
