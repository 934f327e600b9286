"""Experiment configs (ml_collections): `python run_generalist.py --config configs/se.py[:variant]`."""

import importlib

# The generalist's config and each specialist's, one per terrain type (terrains.tiles.TERRAIN_TYPES).
STAGES = ("se", "s2", "bb", "sb")


def for_terrain(terrain: str, variants: str = "proposed"):
    """The config of the stage trained on `terrain` (se for Stones-Everywhere, a specialist's for
    its own) with `variants` (configs.common.VARIANTS): what an evaluation on that terrain sets
    every policy's test up from."""
    for stage in STAGES:
        config = importlib.import_module(f"configs.{stage}").get_config(variants)
        if config.env.terrain.name == terrain:
            return config
    raise ValueError(f"no config in configs/ ({', '.join(STAGES)}) trains on terrain {terrain!r}")
