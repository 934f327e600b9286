"""The paper's navigation task for ANYmal D on risky terrain, as a functional MJX env.

`reset(rng) -> State` and `step(State, action) -> State` act on one env and are meant to be
`jax.vmap`-ed; everything an episode needs (MJX data, tile band and variant, target, clock, last
action, randomized physics, curriculum baseline, reward sums) lives in `State.info`, so the env object
holds only constants. An episode that ends (fall or time-out) resets inside `step`, after the
curriculum moved the robot to its next band; `done` and `reward` belong to the step that ended it,
`obs` to the new episode (Brax's auto-reset convention).

The task (paper Sec. II.A): reach a target position and heading by the end of an episode of random
length T. Targets are `task.target_distance` away from the spawn point in a random direction
(`task.direction = "any"`, Stones-Everywhere) or along +-x (`"x"`, the row and beam terrains). The
episode is a finite horizon: time-outs are terminal and the observation holds the time left.

Observation (all flattened, `LAYOUT`): base linear and angular velocity (base frame), projected
gravity, joint positions (minus the default pose) and velocities, last action, target position in
the base's yaw frame, (cos, sin) of the heading error psi* - psi, time left, and the 25 x 16 height
scan as base height minus terrain height. Uniform noise as ETH's configs add it (`noise`).

Action: 12 joint position offsets; target = default pose + `action_scale` * action, tracked by a PD
law on every physics step (times the motor strength randomization), torques limited by the drives'
torque-speed curve (`anymal_d.drive_torque`: 80 N m, falling to 0 at 7.5 rad/s).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.envs.base import Env, State
from ml_collections import config_dict
from mujoco import mjx
from mujoco.mjx._src import support as mjx_support

from envs import anymal_d, curriculum, hfield_contacts, randomize, rewards, symmetry
from envs.model import TERRAIN_GEOM, build_model
from terrains import grid as terrain_grid
from terrains import scan, tiles

LAYOUT = (("base_lin_vel", 3), ("base_ang_vel", 3), ("gravity", 3), ("joint_pos", 12),
          ("joint_vel", 12), ("last_action", 12), ("target_pos", 2), ("target_heading", 2),
          ("time_left", 1), ("height_scan", 400))
SCAN_CLIP = (-1.0, 2.0)  # m, base height minus terrain height
OBS_CLIP = 100.0  # no observation entry is larger in a sane state


def default_config() -> config_dict.ConfigDict:
    """Stones-Everywhere, the generalist's terrain; configs/*.py override per terrain."""
    return config_dict.ConfigDict(dict(
        terrain=dict(name="stones_everywhere", levels=tuple(range(tiles.NUM_LEVELS)),
                     num_variants=8, tile_size=tiles.TILE_SIZE, resolution=tiles.RESOLUTION, seed=0),
        # Two contacts per (terrain, sphere) pair, not MJX's four: 1.8-2.1x the bare physics rate on
        # the CPU, the same standing, blow-ups and gait within the friction randomization's range
        # (results/sphere_contacts_cpu.md).
        sim=dict(timestep=0.005, decimation=4, iterations=4, ls_iterations=8, impratio=10.0,
                 cone="elliptic", friction=1.0, knee_collision=True, shank_collision=False,
                 sphere_heightfield="surface", sphere_contacts=2),
        control=dict(kp=80.0, kd=2.0, action_scale=0.5, action_clip=10.0),
        task=dict(episode_length=(5.0, 7.0), target_distance=(1.5, 4.9), direction="any",
                  spawn_yaw_range=math.pi, heading_range=math.pi, spawn_jitter=0.2,
                  joint_jitter=0.05, spawn_clearance=0.01, success_radius=0.5),
        # A step whose state is non-finite or moves faster than `blowup_speed` (m/s or rad/s; the
        # drives cap joints near 7.5 rad/s) is a simulation blow-up: MJX's heightfield contacts
        # launched feet that got inside a pit wall, until envs/hfield_contacts.py replaced their
        # collider; the guard stays for what it does not cover. It ends the episode as a fall,
        # its other reward terms are zeroed and it claims no progress, so one blow-up cannot swamp
        # a batch.
        termination=dict(min_base_height=-0.25, blowup_speed=100.0),
        # Uniform noise amplitudes per observation block (legged_gym's, in physical units).
        noise=dict(enabled=True, base_lin_vel=0.1, base_ang_vel=0.2, gravity=0.05, joint_pos=0.01,
                   joint_vel=1.5, height_scan=0.1),
        randomize=randomize.default_config(),
        rewards=rewards.default_config(),
        # review_fraction: the share of episodes played below the frontier; demotion_margin: how
        # much better than random actions a robot must do to stay on its band (envs/curriculum.py).
        curriculum=dict(mode="relaxed", initial_max_band=1, review_fraction=0.0,
                        demotion_margin=0.0),
    ))


def control_dt(sim: config_dict.ConfigDict) -> float:
    """Seconds per control step (policy step) of an env with these `sim` settings."""
    return sim.timestep * sim.decimation


def make_grid(terrain: config_dict.ConfigDict) -> terrain_grid.TerrainGrid:
    """The terrain grid a config names (`flat` is one flat tile, for tests and quick experiments)."""
    if terrain.name == "flat":
        return terrain_grid.flat_grid(terrain.tile_size)
    return terrain_grid.build_grid(terrain.name, levels=tuple(terrain.levels),
                                   num_variants=terrain.num_variants, tile_size=terrain.tile_size,
                                   resolution=terrain.resolution, seed=terrain.seed)


def wrap_angle(a):
    """Angles `a` (any shape) mapped to [-pi, pi]."""
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))


def yaw_of(quat):
    """Heading about the world z axis of a MuJoCo (w, x, y, z) quaternion [4]."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    return jnp.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_to_mat(quat):
    """Rotation matrix [3, 3] of a MuJoCo (w, x, y, z) quaternion [4]."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    return jnp.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def select(pred, on_true, on_false):
    """Leaf by leaf, `on_true` where the scalar `pred` holds, else `on_false` (same pytrees)."""
    return jax.tree_util.tree_map(lambda a, b: jnp.where(pred, a, b), on_true, on_false)


class NavigationEnv(Env):
    """Navigation to a target position and heading on a terrain grid (see the module docstring)."""

    layout = LAYOUT
    reward_terms = rewards.TERMS
    curriculum_modes = curriculum.MODES

    def __init__(self, config: config_dict.ConfigDict, grid: terrain_grid.TerrainGrid | None = None):
        self.config = config
        # Checked first: a bad config is named before the grid and the model are built.
        if config.curriculum.mode not in self.curriculum_modes:
            raise ValueError(f"curriculum.mode {config.curriculum.mode!r} is not one of "
                             f"{self.curriculum_modes}")
        for key in ("review_fraction", "demotion_margin"):
            if not 0.0 <= config.curriculum[key] < 1.0:
                raise ValueError(f"curriculum.{key} must be in [0, 1), got "
                                 f"{config.curriculum[key]!r}")
        # Evaluation (`fixed`) plays every episode on its given band.
        self._review_fraction = (0.0 if config.curriculum.mode == "fixed"
                                 else float(config.curriculum.review_fraction))
        if config.task.direction not in ("any", "x"):
            raise ValueError(f"task.direction must be 'any' or 'x', got {config.task.direction!r}")
        unknown = set(config.rewards.keys()) - set(self.reward_terms)
        if unknown:
            raise ValueError(f"unknown reward terms in config: {sorted(unknown)}; "
                             f"known: {sorted(self.reward_terms)}")
        self.grid = grid if grid is not None else make_grid(config.terrain)
        sim = config.sim
        self.mj_model = build_model(self.grid, timestep=sim.timestep, iterations=sim.iterations,
                                    ls_iterations=sim.ls_iterations, impratio=sim.impratio,
                                    cone=sim.cone, friction=sim.friction,
                                    knee_collision=sim.knee_collision,
                                    shank_collision=sim.shank_collision,
                                    sphere_heightfield=sim.sphere_heightfield,
                                    sphere_contacts=sim.sphere_contacts)
        self.mjx_model = mjx.put_model(self.mj_model)
        self.dt = control_dt(sim)
        self.hmap = scan.HeightMap.from_grid(self.grid)
        self.num_bands = self.grid.num_levels
        self.max_episode_steps = int(math.ceil(config.task.episode_length[1] / self.dt))

        m = self.mj_model
        self._tile_centres = jnp.asarray(self.grid.tile_centres())
        self._band_levels = jnp.asarray(self.grid.levels, dtype=jnp.int32)
        self._default_pose = jnp.asarray(anymal_d.DEFAULT_JOINT_POS)
        self._base_body = m.body("base").id
        self._foot_sites = np.array([m.site(n).id for n in anymal_d.FOOT_SITES])
        self._foot_bodies = np.asarray(m.site_bodyid[self._foot_sites])  # the shanks
        self._friction_geoms = np.array(
            [m.geom(n).id for n in anymal_d.FOOT_GEOMS + anymal_d.KNEE_GEOMS
             + anymal_d.SHANK_GEOMS + (TERRAIN_GEOM,)])
        probes = anymal_d.BASE_PROBES + anymal_d.THIGH_PROBES + anymal_d.SHANK_PROBES
        self._probe_sites = np.array([m.site(n).id for n in probes])
        self._probe_radii = jnp.asarray(m.site_size[self._probe_sites, 0])
        n_base, n_thigh = len(anymal_d.BASE_PROBES), len(anymal_d.THIGH_PROBES)
        # Only the base ends an episode (legged_gym's and Isaac Lab's ANYmal rule): thighs and
        # shanks on the terrain cost the paper's collision penalty, which presumes they touch.
        self._is_base_probe = np.arange(len(probes)) < n_base
        # Probes -> leg segments (4 thighs, 4 shanks) for the collision count.
        thigh_leg = [anymal_d.LEGS.index(n[:2]) for n in anymal_d.THIGH_PROBES]
        shank_leg = [anymal_d.LEGS.index(n[:2]) for n in anymal_d.SHANK_PROBES]
        segment = np.zeros((len(probes), 8), np.float32)
        for i, leg in enumerate(thigh_leg):
            segment[n_base + i, leg] = 1.0
        for i, leg in enumerate(shank_leg):
            segment[n_base + n_thigh + i, 4 + leg] = 1.0
        self._probe_segments = jnp.asarray(segment)
        self._template = mjx.make_data(self.mjx_model)
        self._foot_contacts = self._foot_contact_matrix()
        self._feet_xy_default = self._default_feet_xy()

    # --- Brax Env interface ---------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        return sum(size for _, size in self.layout)

    @property
    def action_size(self) -> int:
        return anymal_d.NUM_JOINTS

    @property
    def backend(self) -> str:
        return "mjx"

    def mirror_observation(self, obs: jax.Array, kind: str) -> jax.Array:
        return symmetry.mirror_observation(obs, self.layout, kind)

    def mirror_action(self, action: jax.Array, kind: str) -> jax.Array:
        return symmetry.mirror_joints(action, kind)

    def reset(self, rng: jax.Array) -> State:
        band_key, rng = jax.random.split(rng)
        top = min(self.config.curriculum.initial_max_band, self.num_bands - 1)
        return self.reset_on_band(rng, jax.random.randint(band_key, (), 0, top + 1))

    def reset_on_band(self, rng: jax.Array, band: jax.Array) -> State:
        """A new episode on tile band `band` (a random variant)."""
        variant_key, episode_key, rng = jax.random.split(rng, 3)
        variant = jax.random.randint(variant_key, (), 0, self.grid.num_variants)
        data, info = self._new_episode(episode_key, jnp.asarray(band, jnp.int32), variant)
        info.update(rng=rng, iteration=jnp.zeros((), jnp.int32), frontier=info["band"],
                    random_baseline=jnp.ones(self.num_bands))
        obs_key, info["rng"] = jax.random.split(info["rng"])
        metrics = {"sum/" + name: jnp.zeros(()) for name in self._active_terms()}
        metrics.update(self._episode_metrics(info, jnp.zeros(()), jnp.zeros((), bool),
                                             jnp.zeros((), bool), jnp.ones(())))
        metrics["blowup"] = jnp.zeros(())
        metrics["arrived"] = jnp.zeros(())
        return State(pipeline_state=data, obs=self._observe(data, info, obs_key),
                     reward=jnp.zeros(()), done=jnp.zeros(()), metrics=metrics, info=info)

    def step(self, state: State, action: jax.Array) -> State:
        info = dict(state.info)
        rng, push_key, band_key, reset_key, obs_key = jax.random.split(info["rng"], 5)
        c = self.config
        action = jnp.clip(action, -c.control.action_clip, c.control.action_clip)
        model = randomize.apply(self.mjx_model, info["physics"], self._base_body,
                                self._friction_geoms)
        data = state.pipeline_state
        push = randomize.push_velocity(push_key, c.randomize, self.dt)
        data = data.replace(qvel=data.qvel.at[:2].add(push))
        data, torque = self._physics(model, data, action, info["physics"])

        info["step"] = info["step"] + 1
        qpos, qvel = data.qpos, data.qvel
        rot = quat_to_mat(qpos[3:7])
        feet_pos = data.site_xpos[self._foot_sites]
        feet_vel = (feet_pos - info["prev_feet_pos"]) / self.dt
        probes = data.site_xpos[self._probe_sites]
        touching = probes[:, 2] - self._probe_radii < scan.height_at(self.hmap, probes[:, :2])
        blowup = ~(jnp.all(jnp.isfinite(qpos)) & jnp.all(jnp.isfinite(qvel))
                   & (jnp.max(jnp.abs(qvel)) < c.termination.blowup_speed))
        fell = (jnp.any(touching & self._is_base_probe)
                | (qpos[2] < c.termination.min_base_height) | blowup)
        time = info["step"] * self.dt
        time_out = time >= info["episode_length"] - 1e-6
        done = fell | time_out
        physical = dict(
            time=time, lin_vel=qvel[:3], ang_vel=qvel[3:6],
            base_lin_acc=(qvel[:3] - info["prev_base_vel"][:3]) / self.dt,
            base_ang_acc=(qvel[3:6] - info["prev_base_vel"][3:]) / self.dt,
            feet_acc=(feet_vel - info["prev_feet_vel"]) / self.dt, joint_vel=qvel[6:],
            action=action, last_action=info["last_action"], torque=torque,
            feet_force=self._feet_force(model, data),
            collisions=jnp.sum(jnp.max(self._probe_segments * touching[:, None], axis=0)),
            terminated=fell.astype(jnp.float32),
            base_height=qpos[2] - scan.height_at(self.hmap, qpos[:2]),
            gravity=rot.T @ jnp.array([0.0, 0.0, -1.0]), iteration=info["iteration"])
        terms = self._reward_terms(physical, data, info)
        terms = {k: jnp.where(jnp.isfinite(v) & (~blowup | (k == "termination")), v, 0.0)
                 for k, v in terms.items()}
        reward = sum(terms.values())
        sums = {k: state.metrics["sum/" + k] * (1.0 - state.done) + v for k, v in terms.items()}
        success, progress, distance = self._outcome(data, info, fell, time_out)
        success = success & ~blowup
        arrived = info["arrived"] | (self._at_goal(data, info) & ~fell)
        blown_progress, blown_distance = self._blowup_outcome(info)
        progress = jnp.where(blowup, blown_progress, progress)
        distance = jnp.where(blowup, blown_distance, distance)
        metrics = {"sum/" + k: v for k, v in sums.items()}
        metrics.update(self._episode_metrics(info, distance, success, fell, progress))
        metrics["blowup"] = blowup.astype(jnp.float32)
        metrics["arrived"] = arrived.astype(jnp.float32)
        info = self._advance_task(info, physical)

        info.update(rng=rng, arrived=arrived, last_action=action, prev_base_vel=qvel[:6],
                    prev_feet_pos=feet_pos, prev_feet_vel=feet_vel)
        frontier = curriculum.next_frontier(info["frontier"], info["band"],
                                            self._next_band(info, success, progress, band_key))
        next_band = curriculum.episode_band(frontier, jax.random.fold_in(band_key, 1),
                                            self._review_fraction)
        variant_key, episode_key = jax.random.split(reset_key)
        variant = jax.random.randint(variant_key, (), 0, self.grid.num_variants)
        fresh_data, fresh_info = self._new_episode(episode_key, next_band, variant)
        data = select(done, fresh_data, data)
        info.update(select(done, fresh_info, {k: info[k] for k in fresh_info}))
        info["frontier"] = jnp.where(done, frontier, info["frontier"])
        obs = self._observe(data, info, obs_key)
        return State(pipeline_state=data, obs=obs, reward=reward, done=done.astype(jnp.float32),
                     metrics=metrics, info=info)

    # --- commands from outside an episode (evaluate.py: waypoints, pushes) ------------------------
    def retarget(self, state: State, target_pos: jax.Array, target_heading: jax.Array,
                 time_left: jax.Array) -> State:
        """`state` with a new command, as the paper's waypoint following gives them: target
        position [2] (world, m), heading [] (rad) and `time_left` [] (s, rounded to whole control
        steps) from now; the observation is recomputed. The episode's clock runs on, so the env
        ends it (and resets) when `time_left` runs out unless it is retargeted before."""
        info = dict(state.info)
        now = info["step"] * self.dt
        info.update(target_pos=jnp.asarray(target_pos, jnp.float32),
                    target_heading=wrap_angle(jnp.asarray(target_heading, jnp.float32)),
                    episode_length=now + jnp.round(time_left / self.dt) * self.dt,
                    start_distance=jnp.linalg.norm(target_pos - state.pipeline_state.qpos[:2]),
                    arrived=jnp.zeros((), bool))
        obs_key, info["rng"] = jax.random.split(info["rng"])
        return state.replace(obs=self._observe(state.pipeline_state, info, obs_key), info=info)

    def push_feet(self, state: State, force: jax.Array) -> State:
        """`state` with `force` ([3] or [4, 3], N, world frame) acting at each foot's centre
        until changed (MJX's `xfrc_applied` on the shanks: the force and its moment about the
        shank's centre of mass). Zero force removes the push."""
        data = state.pipeline_state
        force = jnp.broadcast_to(force, (len(self._foot_bodies), 3))
        arm = data.site_xpos[self._foot_sites] - data.xipos[self._foot_bodies]
        wrench = jnp.concatenate([force, jnp.cross(arm, force)], axis=-1)
        applied = data.xfrc_applied.at[self._foot_bodies].set(wrench)
        return state.replace(pipeline_state=data.replace(xfrc_applied=applied))

    # --- the task: the hooks a variant (envs/velocity.py) overrides --------------------------------
    def _sample_task(self, rng, xy, travel):
        """Task entries of a new episode's info: target position and heading, start distance."""
        c = self.config.task
        heading_key, distance_key = jax.random.split(rng)
        heading = wrap_angle(travel + jax.random.uniform(heading_key, (), minval=-c.heading_range,
                                                         maxval=c.heading_range))
        distance = jax.random.uniform(distance_key, (), minval=c.target_distance[0],
                                      maxval=c.target_distance[1])
        target = xy + distance * jnp.array([jnp.cos(travel), jnp.sin(travel)])
        return dict(target_pos=target, target_heading=heading, start_distance=distance)

    def _task_observation(self, data, info) -> dict:
        qpos = data.qpos
        yaw = yaw_of(qpos[3:7])
        to_target = info["target_pos"] - qpos[:2]
        cos, sin = jnp.cos(yaw), jnp.sin(yaw)
        heading_error = wrap_angle(info["target_heading"] - yaw)
        return {"target_pos": jnp.array([cos * to_target[0] + sin * to_target[1],
                                         -sin * to_target[0] + cos * to_target[1]]),
                "target_heading": jnp.array([jnp.cos(heading_error), jnp.sin(heading_error)]),
                "time_left": (info["episode_length"] - info["step"] * self.dt)[None]}

    def _reward_terms(self, physical: dict, data, info) -> dict:
        to_target = info["target_pos"] - data.qpos[:2]
        distance = jnp.linalg.norm(to_target)
        inputs = rewards.RewardInputs(
            episode_length=info["episode_length"], distance=distance,
            heading_error=wrap_angle(yaw_of(data.qpos[3:7]) - info["target_heading"]),
            to_target=to_target / (distance + 1e-6), **physical)
        return rewards.compute(inputs, self.config.rewards, self.dt)

    def _at_goal(self, data, info):
        """Whether the robot stands where success is counted (within the success radius of the
        target); an episode succeeds at its time-out there, and `arrived` records that it was
        there at some step: one that arrived and did not succeed walked on or fell."""
        distance = jnp.linalg.norm(info["target_pos"] - data.qpos[:2])
        return distance < self.config.task.success_radius

    def _outcome(self, data, info, fell, time_out):
        """(success, progress ratio for the curriculum, distance to the target) of this step."""
        distance = jnp.linalg.norm(info["target_pos"] - data.qpos[:2])
        success = time_out & ~fell & self._at_goal(data, info)
        return success, distance / info["start_distance"], distance

    def _blowup_outcome(self, info):
        """(progress, distance) credited to an episode a blow-up ended: no progress at all."""
        return jnp.ones(()), info["start_distance"]

    def _next_band(self, info, success, progress, rng):
        return curriculum.next_band(info["band"], success, progress, info["random_baseline"], rng,
                                    num_bands=self.num_bands, mode=self.config.curriculum.mode,
                                    demotion_margin=float(self.config.curriculum.demotion_margin))

    def _advance_task(self, info, physical):
        """Task state carried to the next step (nothing for navigation)."""
        return info

    # --- pieces ---------------------------------------------------------------------------------
    def _active_terms(self) -> list[str]:
        return [k for k in self.config.rewards.keys() if self.config.rewards[k].weight != 0.0]

    def _episode_metrics(self, info, distance, success, fell, distance_ratio):
        band = info["band"]
        metrics = {"level": self._band_levels[band].astype(jnp.float32),
                   "level_hist": jax.nn.one_hot(band, self.num_bands),
                   "distance": distance, "success": success.astype(jnp.float32),
                   "fell": fell.astype(jnp.float32), "distance_ratio": distance_ratio,
                   "episode_time": info["step"] * self.dt}
        if self._review_fraction:  # without review episodes the frontier is `level`
            metrics["frontier_level"] = self._band_levels[info["frontier"]].astype(jnp.float32)
        return metrics

    def use_collider(self) -> None:
        """Puts this env's sphere-heightfield collider in MJX's table, which is process-wide and
        read when a step is traced: called by every function here that steps or collides this
        model, so that an env built later with another collider cannot change this env's steps."""
        hfield_contacts.use(self.config.sim.sphere_heightfield, self.config.sim.sphere_contacts)

    def _physics(self, model, data, action, physics: randomize.PhysicsParams):
        """`decimation` physics steps under the PD law: (data, applied torque of the last one)."""
        self.use_collider()
        c = self.config.control
        target = self._default_pose + c.action_scale * action

        def substep(data, _):
            desired = c.kp * (target - data.qpos[7:]) - c.kd * data.qvel[6:]
            applied = anymal_d.drive_torque(desired * physics.motor_strength, data.qvel[6:])
            data = mjx.step(model, data.replace(ctrl=applied))
            return data, applied

        data, applied = jax.lax.scan(substep, data, None, length=self.config.sim.decimation)
        return data, applied[-1]

    def _foot_contact_matrix(self) -> np.ndarray:
        """[contacts of dim 3, 4] one-hot: which foot each contact slot belongs to."""
        self.use_collider()
        # The slots' geoms are fixed by the model's collision pairs, not by the state: colliding
        # the template alone gives them, without compiling a whole `mjx.forward` (10-15 s a model
        # on a CPU, for every env built).
        contact = jax.jit(lambda m, d: mjx.collision(m, d)._impl.contact)(self.mjx_model,
                                                                        self._template)
        data = self._template.tree_replace({"_impl.contact": contact})
        _, slots = mjx_support.contact_force_dim(self.mjx_model, data, 3)
        geoms = np.asarray(contact.geom)[slots]
        feet = [self.mj_model.geom(n).id for n in anymal_d.FOOT_GEOMS]
        return np.stack([np.any(geoms == f, axis=1) for f in feet], axis=1).astype(np.float32)

    def _default_feet_xy(self) -> jax.Array:
        """[4, 2] foot positions in the default pose, relative to the base, heading +x."""
        data = mujoco.MjData(self.mj_model)
        data.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        data.qpos[7:] = anymal_d.DEFAULT_JOINT_POS
        mujoco.mj_kinematics(self.mj_model, data)
        return jnp.asarray(data.site_xpos[self._foot_sites, :2] - data.qpos[:2])

    def _spawn_jitter(self, yaw) -> jax.Array:
        """[2] per-axis bound of the spawn offset at `yaw` that keeps the default footprint on
        the spawn platform: `task.spawn_jitter`, less where the turned footprint leaves no room
        (robots spawned with a foot over a pit at the high levels)."""
        cos, sin = jnp.cos(yaw), jnp.sin(yaw)
        feet = self._feet_xy_default @ jnp.array([[cos, sin], [-sin, cos]])
        room = 0.5 * tiles.SPAWN_SIZE - anymal_d.FOOT_RADIUS - jnp.max(jnp.abs(feet), axis=0)
        return jnp.clip(room, 0.0, self.config.task.spawn_jitter)

    def _feet_force(self, model, data) -> jax.Array:
        """[4] magnitude of each foot's total contact force, N."""
        force, slots = mjx_support.contact_force_dim(model, data, 3)
        frames = data._impl.contact.frame[slots]
        world = jnp.einsum("ci,cij->cj", force[:, :3], frames)
        return jnp.linalg.norm(self._foot_contacts.T @ world, axis=-1)

    def _new_episode(self, rng, band, variant):
        """MJX data and episode info of a fresh episode on tile (band, variant)."""
        c = self.config.task
        keys = jax.random.split(rng, 9)
        centre = self._tile_centres[band, variant]
        if c.direction == "any":
            travel = jax.random.uniform(keys[1], (), minval=-jnp.pi, maxval=jnp.pi)
        else:
            travel = jnp.where(jax.random.bernoulli(keys[1]), 0.0, jnp.pi)
        yaw = travel + jax.random.uniform(keys[2], (), minval=-c.spawn_yaw_range,
                                          maxval=c.spawn_yaw_range)
        xy = centre + self._spawn_jitter(yaw) * jax.random.uniform(keys[0], (2,), minval=-1.0,
                                                                   maxval=1.0)
        length = jax.random.uniform(keys[5], (), minval=c.episode_length[0],
                                    maxval=c.episode_length[1])
        # Whole control steps, so that the time-out falls on a step.
        length = jnp.round(length / self.dt) * self.dt
        joints = self._default_pose + jax.random.uniform(
            keys[6], (anymal_d.NUM_JOINTS,), minval=-c.joint_jitter, maxval=c.joint_jitter)
        z = anymal_d.DEFAULT_BASE_HEIGHT + scan.height_at(self.hmap, xy)
        quat = jnp.array([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)])
        qpos = jnp.concatenate([xy, z[None], quat, joints])
        data = self._template.replace(qpos=qpos, qvel=jnp.zeros_like(self._template.qvel))
        data = mjx.kinematics(self.mjx_model, data)
        # The lowest foot starts `spawn_clearance` above the terrain under it. At a fixed base
        # height the joint jitter and the stones sank feet up to 1 cm into the ground (the contact
        # pushed back with up to 23 kN in the first steps) or dropped the robot by up to 8 cm.
        feet = data.site_xpos[self._foot_sites]
        clearance = feet[:, 2] - anymal_d.FOOT_RADIUS - scan.height_at(self.hmap, feet[:, :2])
        qpos = qpos.at[2].add(c.spawn_clearance - jnp.min(clearance))
        data = mjx.kinematics(self.mjx_model, data.replace(qpos=qpos))
        physics = randomize.sample(keys[7], self.config.randomize, self.config.sim.friction)
        info = dict(band=band, variant=variant, step=jnp.zeros((), jnp.int32),
                    episode_length=length, last_action=jnp.zeros(anymal_d.NUM_JOINTS),
                    prev_base_vel=jnp.zeros(6), prev_feet_pos=data.site_xpos[self._foot_sites],
                    prev_feet_vel=jnp.zeros((4, 3)), physics=physics, arrived=jnp.zeros((), bool),
                    **self._sample_task(keys[3], xy, travel))
        return data, info

    def _observe(self, data, info, rng) -> jax.Array:
        qpos, qvel = data.qpos, data.qvel
        rot = quat_to_mat(qpos[3:7])
        yaw = yaw_of(qpos[3:7])
        drift = info["physics"].scan_drift
        heights = scan.height_scan(self.hmap, qpos[:2], yaw, drift[:2]) + drift[2]
        blocks = {
            "base_lin_vel": rot.T @ qvel[:3], "base_ang_vel": qvel[3:6],
            "gravity": rot.T @ jnp.array([0.0, 0.0, -1.0]),
            "joint_pos": qpos[7:] - self._default_pose, "joint_vel": qvel[6:],
            "last_action": info["last_action"],
            "height_scan": jnp.clip(qpos[2] - heights, *SCAN_CLIP),
            **self._task_observation(data, info),
        }
        obs = jnp.concatenate([blocks[name] for name, _ in self.layout])
        noise = self.config.noise
        if noise.enabled:
            scale = jnp.concatenate([jnp.full(size, noise[name] if name in noise else 0.0)
                                     for name, size in self.layout])
            obs = obs + scale * jax.random.uniform(rng, obs.shape, minval=-1.0, maxval=1.0)
        return jnp.clip(jnp.where(jnp.isfinite(obs), obs, 0.0), -OBS_CLIP, OBS_CLIP)
