"""Actor and critic: Brax's PPO networks with the paper's sizes, Gaussian actions with a learned std."""

from __future__ import annotations

import jax
from brax.training.acme import running_statistics
from brax.training.agents.ppo import networks as ppo_networks
from flax import linen
from ml_collections import config_dict

ACTIVATIONS = {"elu": linen.elu, "relu": linen.relu, "swish": linen.swish, "tanh": linen.tanh}


def make_ppo_networks(observation_size: int, action_size: int,
                      config: config_dict.ConfigDict) -> ppo_networks.PPONetworks:
    """MLP actor and critic on normalized, flattened observations.

    The actor outputs the mean of a Gaussian (no tanh squashing, as rsl_rl) and a state-independent
    standard deviation per action (`noise_std_type="scalar"`, initialised at `init_noise_std`).
    """
    if config.activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {config.activation!r}; expected one of "
                         f"{sorted(ACTIVATIONS)}")
    return ppo_networks.make_ppo_networks(
        observation_size, action_size,
        preprocess_observations_fn=running_statistics.normalize,
        policy_hidden_layer_sizes=tuple(config.policy_hidden_sizes),
        value_hidden_layer_sizes=tuple(config.value_hidden_sizes),
        activation=ACTIVATIONS[config.activation], distribution_type="normal",
        noise_std_type="scalar", init_noise_std=config.init_noise_std)


def scale_mean_layer(policy_params, scale: float):
    """The actor's params with the layer that outputs the Gaussian mean scaled by `scale` (kernel
    and bias): the initial mean is near zero and the initial policy near symmetric.

    With `noise_std_type="scalar"` Brax's actor is an MLP of hidden layers followed by one Dense
    layer for the mean (`Dense_0`) and a separate `std_param`.
    """
    return _scale_actor_part(policy_params, "Dense_0", "mean layer", scale)


def scale_action_std(policy_params, scale: float):
    """The actor's params with its state-independent action std (`std_param`) times `scale`: the
    same mean, a `scale` times wider Gaussian."""
    return _scale_actor_part(policy_params, "std_param", "action std", scale)


def _scale_actor_part(policy_params, name: str, what: str, scale: float):
    params = policy_params["params"]
    if name not in params:
        raise ValueError(f"expected the actor's {what} {name!r} among {sorted(params)}; "
                         "Brax's PPO network layout has changed")
    scaled = jax.tree_util.tree_map(lambda x: x * scale, params[name])
    return {**policy_params, "params": {**params, name: scaled}}
