"""What every experiment config shares: env, trainer and run settings, and the variant switches."""

from __future__ import annotations

from ml_collections import config_dict

import envs
from agents import parallel, ppo

# Ablation and size variants, combinable with commas: `configs/se.py:tiny,no_curiosity`.
VARIANTS = ("proposed", "no_curriculum", "no_curiosity", "no_augmentation", "velocity", "tiny")


def base_config(env_name: str = "navigation") -> config_dict.ConfigDict:
    config = config_dict.ConfigDict()
    config.env_name = env_name
    config.env = envs.default_config(env_name)
    config.update(ppo.default_config())
    config.run = config_dict.ConfigDict(dict(
        num_iterations=8000, save_every=100, seed=0, calibration_envs=1024,
        max_checkpoints=3,
        # Stop (and save) once this much wall-clock time has passed in the loop; 0: no limit.
        # For time-boxed machines: the next start with the same workdir resumes.
        time_limit_minutes=0.0))
    config.parallel = parallel.default_config()
    return config


def variant_names(variants: str) -> list[str]:
    """The names in a comma-separated variant string; unknown names raise."""
    names = [v.strip() for v in variants.split(",") if v.strip()]
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        raise ValueError(f"unknown config variant(s) {unknown}; expected some of {VARIANTS}")
    return names


def apply_variants(config: config_dict.ConfigDict, variants: str) -> config_dict.ConfigDict:
    """Applies comma-separated variants; unknown names raise before anything is built."""
    names = variant_names(variants)
    if "velocity" in names:  # "w/o navigation": velocity tracking with curiosity and augmentation
        env = envs.default_config("velocity")
        env.terrain = config.env.terrain
        env.randomize = config.env.randomize
        config.env_name, config.env = "velocity", env
        config.rnd.pays_after_arrival = True  # velocity tracking has no target to arrive at
    if "no_curriculum" in names:  # "w/o curriculum": Rudin et al. 2022's rule
        config.env.curriculum.mode = "standard"
    if "no_curiosity" in names:
        config.rnd.enabled = False
    if "no_augmentation" in names:
        config.augment.enabled = False
    if "tiny" in names:  # a few iterations on a CPU in minutes
        config.env.terrain.update(levels=(0, 9), num_variants=1, tile_size=4.0)
        config.env.task.target_distance = (0.5, 1.5)
        config.env.task.episode_length = (1.0, 1.4)
        config.ppo.update(num_envs=8, unroll_length=8, num_epochs=2, num_minibatches=2,
                          policy_hidden_sizes=(32, 32), value_hidden_sizes=(32, 32))
        config.rnd.update(predictor_hidden_sizes=(16,), target_hidden_sizes=(16,), output_size=4)
        config.run.update(num_iterations=3, save_every=2, calibration_envs=4)
    return config


def generalist_ppo(config: config_dict.ConfigDict) -> config_dict.ConfigDict:
    """The generalist's PPO departures (discount 0.995, no entropy bonus; reasons in configs/se.py),
    kept by the specialists too: they finetune its critic, whose values are returns at 0.995."""
    config.ppo.update(discount=0.995, entropy_coef=0.0)
    return config


def specialist_config(terrain: str, *, episode_length, target_distance, num_iterations: int,
                      variants: str) -> config_dict.ConfigDict:
    """A specialist on a terrain whose course runs along x (paper Sec. II.C, Table I).

    Targets lie ahead or behind along the course; the robot spawns facing along it (+-0.5 rad) and
    the target heading is the course direction (+-0.3 rad).
    """
    if "velocity" in variant_names(variants):
        raise ValueError("the 'velocity' variant (w/o navigation) is the generalist's ablation, "
                         "configs/se.py:velocity; the specialists' rewards are navigation terms")
    config = generalist_ppo(base_config("navigation"))
    config.env.terrain.name = terrain
    config.env.task.update(direction="x", episode_length=episode_length,
                           target_distance=target_distance, spawn_yaw_range=0.5,
                           heading_range=0.3)
    config.run.num_iterations = num_iterations
    return apply_variants(config, variants)


def s2_bb_rewards(rewards: config_dict.ConfigDict) -> None:
    """The reward overrides the paper's table marks for both "S2" and "BB"."""
    rewards.position_tracking.update(weight=25.0, duration=4.0)
    rewards.heading_tracking.update(weight=12.0, radius=2.5, duration=4.0)
    rewards.aggressive_motion.weight = -5.0
    rewards.stand_pose.weight = -5.0


def keep_the_lower_levels(config: config_dict.ConfigDict) -> None:
    """Three measured departures for the specialists, from their first iteration on. They were
    measured on runs resumed past their first hundreds of iterations, where the paper's settings
    lost the lower levels or got stuck on an upper one:

    - review episodes (`env.curriculum.review_fraction=0.3`): 30 % of the episodes are played on a
      band drawn from 0 to the robot's frontier. Without them the paper's relaxed curriculum moved
      every robot to the upper levels and the lower ones were lost: Stones-2Rows 451-691 spent not
      one episode on level 0 and fell from 0.265 to 0.130 there (results/s2ab_h100.md);
      Balance-Beams 800-1209 played 0.13 % of its episodes on levels 0-2, and its 1209 crossed
      none of 200 level-0 trials, where the run beside it with both departures crossed 0.505
      (results/rev_h200.md);
    - no curiosity after arrival (`rnd.pays_after_arrival=False`, as the generalist's): with it,
      review episodes alone kept 21 % of the level-0 robots at the target, with this 37 %
      (results/s2_pace_cpu.md);
    - a demotion margin (`env.curriculum.demotion_margin=0.2`): a robot keeps its band only if it
      beats random actions' remaining-distance ratio by 0.2. With the paper's 0, Balance-Beams'
      level 7 held 55 % of the robots and none of its episodes succeeded; resumed side by side from
      1207 for ~190 iterations on an H100, the margin's arm succeeded in 0.525 of 200 trials a
      level over levels 0-6 at 3.5 m, the control's 0.277; Stones-2Rows with it from 1346 to 1539
      went from 0.444 to 0.526, its robots' mean frontier still falling at the end (7.45 to
      3.67; results/rev6_h100.md).
    """
    config.env.curriculum.review_fraction = 0.3
    config.env.curriculum.demotion_margin = 0.2
    config.rnd.pays_after_arrival = False
