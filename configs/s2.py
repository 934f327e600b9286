"""Specialist on Stones-2Rows, finetuned from the generalist (2000 iterations in the paper).

Table I: episodes of 6-8 s, targets 3.5-4.5 m, height-scan drift +-5 cm; the reward table's "S2"
overrides (longer position and heading windows with larger weights, aggressive-motion and stand-pose
terms).

Two measured departures from the paper, for this specialist only:
- review episodes (`env.curriculum.review_fraction=0.3`): 30 % of the episodes are played on a band
  drawn from 0 to the robot's curriculum frontier. Without them the robots of a resumed run spent
  iterations 451-691 on levels 5-8 (not one episode on level 0) and lost the lower levels: 0.130
  on level 0 where the run's 450 had 0.265 (200 trials, 3.5 m);
- no curiosity after arrival (`rnd.pays_after_arrival=False`, as the generalist's): in 100-iteration
  CPU previews review episodes alone kept 21 % of the level-0 robots at the target, with this
  37 % (results/s2_pace_cpu.md).
With both, the run resumed from 450 to 689 succeeded in 0.244 of the trials over levels 0-6 against
450's 0.180 and the control's 0.114 (results/s2ab_h100.md).
"""

from configs import common


def get_config(variants: str = "proposed"):
    config = common.specialist_config("stones_2rows", episode_length=(6.0, 8.0),
                                      target_distance=(3.5, 4.5), num_iterations=2000,
                                      variants=variants)
    config.env.randomize.scan_drift.update(enabled=True, range=0.05)
    common.s2_bb_rewards(config.env.rewards)
    config.env.curriculum.review_fraction = 0.3
    config.rnd.pays_after_arrival = False
    return config
