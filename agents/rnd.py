"""Random network distillation on state-action pairs (the paper's curiosity, after Sun et al. 2022).

A frozen, randomly initialised target M2 and a trained predictor M1 read the same input, the
normalized observation concatenated with the action. The intrinsic reward is
`c_curio * mean_k |M1(s, a)_k - M2(s, a)_k|`, and M1 is trained with the mean L1 loss on visited
pairs, so familiar pairs stop paying. The predictor is trained in the same gradient step as PPO
(its loss weighted by `loss_weight`), with its own parameters in the same optimizer.
"""

from __future__ import annotations

from typing import Sequence

import jax
import jax.numpy as jnp
from brax.training.acme import running_statistics
from flax import linen


class MLP(linen.Module):
    hidden_sizes: Sequence[int]
    output_size: int

    @linen.compact
    def __call__(self, x):
        for size in self.hidden_sizes:
            x = linen.elu(linen.Dense(size)(x))
        return linen.Dense(self.output_size)(x)


class RND:
    """The two networks of RND and their reward and loss (pure functions of parameters)."""

    def __init__(self, observation_size: int, action_size: int, predictor_hidden_sizes,
                 target_hidden_sizes, output_size: int):
        self.input_size = observation_size + action_size
        self.predictor = MLP(tuple(predictor_hidden_sizes), output_size)
        self.target = MLP(tuple(target_hidden_sizes), output_size)

    def init(self, rng: jax.Array) -> tuple[dict, dict]:
        """(predictor params, target params)."""
        predictor_key, target_key = jax.random.split(rng)
        dummy = jnp.zeros((1, self.input_size))
        return self.predictor.init(predictor_key, dummy), self.target.init(target_key, dummy)

    def inputs(self, normalizer, obs, action) -> jax.Array:
        """[..., O + A] what both networks read: the normalized observation and the action."""
        return jnp.concatenate([running_statistics.normalize(obs, normalizer), action], axis=-1)

    def error(self, predictor_params, target_params, normalizer, obs, action) -> jax.Array:
        """[...] mean absolute prediction error per state-action pair."""
        x = self.inputs(normalizer, obs, action)
        target = jax.lax.stop_gradient(self.target.apply(target_params, x))
        return jnp.mean(jnp.abs(self.predictor.apply(predictor_params, x) - target), axis=-1)

    def loss(self, predictor_params, target_params, normalizer, obs, action) -> jax.Array:
        """The predictor's mean L1 loss over a batch."""
        return jnp.mean(self.error(predictor_params, target_params, normalizer, obs, action))
