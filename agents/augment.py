"""Symmetry-based data augmentation: each minibatch becomes four (original, left-right, front-back,
both mirrors), as Hoeller et al. 2023 and the paper do.

Mirrored state-action pairs get the same advantages, returns, old values and behaviour log-
probabilities as their originals, so the actor and critic are pushed toward symmetric actions and
values (rsl_rl's symmetry extension does the same). The trainer knows nothing about the robot: it
calls the env's `mirror_observation(obs, kind)` and `mirror_action(action, kind)`.
"""

from __future__ import annotations

from typing import Callable

import jax.numpy as jnp

MIRRORS = ("lr", "fb", "both")
MIRRORED_FIELDS = ("obs", "action")


def augment(batch: dict, mirror_observation: Callable, mirror_action: Callable,
            kinds=MIRRORS) -> dict:
    """[N, ...] minibatch -> [(1 + len(kinds)) N, ...]: originals first, then each mirror in order.

    `obs` and `action` are mirrored; every other field is repeated unchanged.
    """
    out = {}
    for name, value in batch.items():
        if name == "obs":
            copies = [mirror_observation(value, kind) for kind in kinds]
        elif name == "action":
            copies = [mirror_action(value, kind) for kind in kinds]
        else:
            copies = [value] * len(kinds)
        out[name] = jnp.concatenate([value] + copies, axis=0)
    return out
