"""The PPO loss on precomputed advantages and returns (so that mirrored samples can share them).

Clipped surrogate, clipped value loss and an entropy bonus, as rsl_rl's PPO; Brax's networks give the
action distribution. `batch` fields (all [N, ...]):
  obs, action (the Gaussian sample), old_log_prob, advantage, target_value (the GAE return),
  old_value.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def ppo_loss(policy_params, value_params, normalizer, batch: dict, rng: jax.Array, networks, *,
             clip_epsilon: float, value_clip: bool, value_loss_coef: float,
             entropy_coef: float, num_original: int | None = None) -> tuple[jax.Array, dict]:
    """Scalar loss and its parts.

    `num_original`: for an augmented batch, how many leading samples are the originals; the clip
    fraction is then reported for them and, as `clip_fraction_mirrored`, for the mirrored rest.
    """
    dist = networks.parametric_action_distribution
    logits = networks.policy_network.apply(normalizer, policy_params, batch["obs"])
    log_prob = dist.log_prob(logits, batch["action"])
    ratio = jnp.exp(log_prob - batch["old_log_prob"])
    advantage = batch["advantage"]
    surrogate = jnp.minimum(ratio * advantage,
                            jnp.clip(ratio, 1 - clip_epsilon, 1 + clip_epsilon) * advantage)
    policy_loss = -jnp.mean(surrogate)

    value = networks.value_network.apply(normalizer, value_params, batch["obs"])
    unclipped = (value - batch["target_value"]) ** 2
    if value_clip:
        clipped_value = batch["old_value"] + jnp.clip(value - batch["old_value"], -clip_epsilon,
                                                      clip_epsilon)
        value_loss = jnp.mean(jnp.maximum(unclipped, (clipped_value - batch["target_value"]) ** 2))
    else:
        value_loss = jnp.mean(unclipped)

    entropy = jnp.mean(dist.entropy(logits, rng))
    total = policy_loss + value_loss_coef * value_loss - entropy_coef * entropy
    clipped = jnp.abs(ratio - 1) > clip_epsilon
    parts = {"policy_loss": policy_loss, "value_loss": value_loss, "entropy": entropy,
             "clip_fraction": jnp.mean(clipped[:num_original])}
    if num_original is not None:
        parts["clip_fraction_mirrored"] = jnp.mean(clipped[num_original:])
    return total, parts


def gaussian_kl(old_loc, old_scale, loc, scale) -> jax.Array:
    """KL(old || new) of diagonal Gaussians, summed over the action dimensions: [...]."""
    return jnp.sum(jnp.log(scale / old_scale)
                   + (old_scale ** 2 + (old_loc - loc) ** 2) / (2 * scale ** 2) - 0.5, axis=-1)
