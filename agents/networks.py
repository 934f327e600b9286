"""Actor and critic: Brax's PPO networks with the paper's sizes, Gaussian actions with a learned std."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.training import networks as brax_networks
from brax.training.acme import running_statistics
from brax.training.agents.ppo import networks as ppo_networks
from flax import linen
from ml_collections import config_dict

ACTIVATIONS = {"elu": linen.elu, "relu": linen.relu, "swish": linen.swish, "tanh": linen.tanh}
COMPUTE_DTYPES = {"float32": jnp.float32, "bfloat16": jnp.bfloat16}
# "auto": bfloat16 where matrix units make it pay, float32 on the CPU, which has none. On an H100
# bfloat16 took 14 % off a training iteration at 8192 robots, and a Balance-Beams resume learnt as
# with float32 (the same KL, clip fraction and action std per update); on 2 CPU cores the
# learning step ran 0.86x as fast (results/compute_dtype.md).
AUTO_COMPUTE_DTYPE = {"cpu": "float32"}
# The actor's output params in Brax's PPO network layout (`noise_std_type="scalar"`): the Dense
# layer that outputs the Gaussian mean and the state-independent std. Both stay float32 under a
# bfloat16 `compute_dtype`, as does the critic's last layer.
POLICY_MEAN_LAYER, POLICY_STD = "Dense_0", "std_param"


def make_ppo_networks(observation_size: int, action_size: int,
                      config: config_dict.ConfigDict) -> ppo_networks.PPONetworks:
    """MLP actor and critic on normalized, flattened observations.

    The actor outputs the mean of a Gaussian (no tanh squashing, as rsl_rl) and a state-independent
    standard deviation per action (`noise_std_type="scalar"`, initialised at `init_noise_std`).

    `config.compute_dtype` "bfloat16" runs the hidden layers in bfloat16 (the normalized
    observations and those layers' params cast on the way in, so their gradients reach the
    float32 params); the output layers stay in float32, so the action mean, its std and the
    value come out in float32. Params, optimizer and checkpoints are float32 either way; "auto"
    is `resolve_compute_dtype`'s choice for JAX's default backend.
    """
    if config.activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {config.activation!r}; expected one of "
                         f"{sorted(ACTIVATIONS)}")
    dtype = COMPUTE_DTYPES[resolve_compute_dtype(config.compute_dtype)]

    def normalize(obs, statistics):
        return running_statistics.normalize(obs, statistics).astype(dtype)

    nets = ppo_networks.make_ppo_networks(
        observation_size, action_size,
        preprocess_observations_fn=normalize,
        policy_hidden_layer_sizes=tuple(config.policy_hidden_sizes),
        value_hidden_layer_sizes=tuple(config.value_hidden_sizes),
        activation=ACTIVATIONS[config.activation], distribution_type="normal",
        noise_std_type="scalar", init_noise_std=config.init_noise_std)
    if dtype == jnp.float32:
        return nets
    value_output = f"hidden_{len(config.value_hidden_sizes)}"
    return nets.replace(
        policy_network=_hidden_layers_in(nets.policy_network, dtype,
                                         (POLICY_MEAN_LAYER, POLICY_STD)),
        value_network=_hidden_layers_in(nets.value_network, dtype, (value_output,)))


def resolve_compute_dtype(name: str, backend: str | None = None) -> str:
    """`ppo.compute_dtype` as a key of COMPUTE_DTYPES: "auto" becomes float32 on the CPU and
    bfloat16 on other backends (`backend`, by default JAX's default backend)."""
    if name == "auto":
        return AUTO_COMPUTE_DTYPE.get(backend or jax.default_backend(), "bfloat16")
    if name not in COMPUTE_DTYPES:
        raise ValueError(f"ppo.compute_dtype must be one of {sorted(COMPUTE_DTYPES) + ['auto']}, "
                         f"got {name!r}")
    return name


def _hidden_layers_in(network: brax_networks.FeedForwardNetwork, dtype,
                      float32_layers: tuple[str, ...]) -> brax_networks.FeedForwardNetwork:
    """`network` applied with its params cast to `dtype` except the top-level `float32_layers`;
    flax's Dense computes in its input's and params' common type, so the float32 output layers
    lift the result back to float32."""

    def apply(normalizer_params, params, obs):
        layers = params["params"]
        missing = set(float32_layers) - set(layers)
        if missing:
            raise ValueError(f"expected the output layers {sorted(missing)} among "
                             f"{sorted(layers)}; Brax's PPO network layout has changed")
        cast = {name: layer if name in float32_layers
                else jax.tree_util.tree_map(lambda x: x.astype(dtype), layer)
                for name, layer in layers.items()}
        return network.apply(normalizer_params, {**params, "params": cast}, obs)

    return brax_networks.FeedForwardNetwork(init=network.init, apply=apply)


def scale_mean_layer(policy_params, scale: float):
    """The actor's params with the layer that outputs the Gaussian mean scaled by `scale` (kernel
    and bias): the initial mean is near zero and the initial policy near symmetric.

    With `noise_std_type="scalar"` Brax's actor is an MLP of hidden layers followed by one Dense
    layer for the mean (`Dense_0`) and a separate `std_param`.
    """
    return _scale_actor_part(policy_params, POLICY_MEAN_LAYER, "mean layer", scale)


def scale_action_std(policy_params, scale: float):
    """The actor's params with its state-independent action std (`std_param`) times `scale`: the
    same mean, a `scale` times wider Gaussian."""
    return _scale_actor_part(policy_params, POLICY_STD, "action std", scale)


def _scale_actor_part(policy_params, name: str, what: str, scale: float):
    params = policy_params["params"]
    if name not in params:
        raise ValueError(f"expected the actor's {what} {name!r} among {sorted(params)}; "
                         "Brax's PPO network layout has changed")
    scaled = jax.tree_util.tree_map(lambda x: x * scale, params[name])
    return {**policy_params, "params": {**params, name: scaled}}
