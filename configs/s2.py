"""Specialist on Stones-2Rows, finetuned from the generalist (2000 iterations in the paper).

Table I: episodes of 6-8 s, targets 3.5-4.5 m, height-scan drift +-5 cm; the reward table's "S2"
overrides (longer position and heading windows with larger weights, aggressive-motion and stand-pose
terms).

Three measured departures from the paper, review episodes, no curiosity after arrival and a
demotion margin (`common.keep_the_lower_levels`, shared with Balance-Beams). With the first two,
the run resumed from 450 to 689 succeeded in 0.244 of the trials over levels 0-6 against 450's
0.180 and the control's 0.114 (results/s2ab_h100.md); with the margin too, from 1346 (0.444) to
1539, 0.526 (results/rev6_h100.md).
"""

from configs import common


def get_config(variants: str = "proposed"):
    config = common.specialist_config("stones_2rows", episode_length=(6.0, 8.0),
                                      target_distance=(3.5, 4.5), num_iterations=2000,
                                      variants=variants)
    config.env.randomize.scan_drift.update(enabled=True, range=0.05)
    common.s2_bb_rewards(config.env.rewards)
    common.keep_the_lower_levels(config)
    return config
