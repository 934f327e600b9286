"""The generalist on Stones-Everywhere (10 levels), the paper's proposed method.

Variants (`configs/se.py:VARIANT[,VARIANT]`): `no_curriculum`, `no_curiosity`, `no_augmentation`,
`velocity` (w/o navigation), `tiny` (a CPU-sized run).
"""

from configs import common

# An iteration count no run reaches (the env compares it with an int32 counter).
WHOLE_RUN = 2**31 - 1


def generalist_settings(config):
    """Where the generalist departs from the paper's tables or from legged_gym's PPO defaults (the
    paper gives neither the discount nor the entropy bonus), each for a measured reason:

      - "Move in Direction" for the whole run, not the first 150 iterations: ended at 150, the
        robots stop closing in on their targets (remaining-distance ratio 0.88 -> 0.92 over 75
        iterations; kept on, 0.79 -> 0.64; results/mid_duration_cpu.md). Ended at 1000, success
        fell at once (4.7 % -> 3.3 %, results/scratch_h100.md); resumed side by side at 4096
        robots for ~490 iterations, the arm with it on succeeded 1.8-3.5x as often on each of
        levels 0-5 and climbed to mean level 6.4; the arm without it was demoted to 1.8
        (results/mid_arms_h100.md).
      - discount 0.995, not 0.99: "Position Tracking" pays only in the last 2 s of a 5-7 s episode;
        from the same checkpoint 0.995 doubled the success rate after ~250 iterations on flat
        ground (11.8 % vs 5.9 %); results/discount_cpu.md.
      - no entropy bonus: with it the action std rose (0.98 -> 1.01) in the standing phase, without
        it the std falls as the policy sharpens and nothing else changed; results/entropy_cpu.md.
      - no curiosity once the robot has reached its target in an episode (the paper pays it on
        every step): from the same checkpoint at 2048 robots for 213 iterations it fell less
        (1.6 % of 512 level-0 read-out episodes against 3.7 %, 1.2 % against 11.3 % on flat
        ground) and crossed as often (26.8 % against 28.1 %); results/hold_ab_h200.md.
    The specialists keep the two PPO settings (`common.generalist_ppo`), not the first or the last.
    The termination penalty (-50 once), the initial std (0.5) and the curiosity reward per control
    step (50 times the paper's weight as rsl_rl applies it, x dt) are env and PPO defaults, with
    their reasons there (envs/rewards.py, results/ab1_h200.md, Trainer.intrinsic_reward).
    """
    config.env.rewards.move_in_direction.iterations = WHOLE_RUN
    config.rnd.pays_after_arrival = False
    return common.generalist_ppo(config)


def get_config(variants: str = "proposed"):
    return common.apply_variants(generalist_settings(common.base_config("navigation")), variants)
