"""A point-mass navigation task with the env interface the trainer needs, small enough to learn on a
CPU in seconds: observe the target's offset, command a velocity, be rewarded for closing in."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State

_SIGNS = {"lr": jnp.array([1.0, -1.0]), "fb": jnp.array([-1.0, 1.0]), "both": jnp.array([-1.0, -1.0])}


class PointNavigation(Env):
    dt = 0.1
    episode_steps = 20

    @property
    def observation_size(self):
        return 2

    @property
    def action_size(self):
        return 2

    @property
    def backend(self):
        return "none"

    def mirror_observation(self, obs, kind):
        return obs * _SIGNS[kind]

    def mirror_action(self, action, kind):
        return action * _SIGNS[kind]

    def reset(self, rng):
        key, rng = jax.random.split(rng)
        offset = jax.random.uniform(key, (2,), minval=-1.0, maxval=1.0)
        return State(pipeline_state=None, obs=offset, reward=jnp.zeros(()), done=jnp.zeros(()),
                     metrics={"sum/progress": jnp.zeros(())},
                     info={"rng": rng, "step": jnp.zeros((), jnp.int32),
                           "iteration": jnp.zeros((), jnp.int32)})

    def step(self, state, action):
        offset = state.obs - self.dt * jnp.clip(action, -1.0, 1.0)
        reward = (jnp.linalg.norm(state.obs) - jnp.linalg.norm(offset)) - 0.01 * jnp.sum(action ** 2)
        step = state.info["step"] + 1
        done = step >= self.episode_steps
        fresh = self.reset(state.info["rng"])
        total = state.metrics["sum/progress"] * (1.0 - state.done) + reward
        obs = jnp.where(done, fresh.obs, offset)
        info = dict(state.info, rng=fresh.info["rng"], step=jnp.where(done, 0, step))
        return state.replace(obs=obs, reward=reward, done=done.astype(jnp.float32),
                             metrics={"sum/progress": total}, info=info)
