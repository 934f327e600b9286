"""Specialist on Balance-Beams, finetuned from the generalist (3000 iterations in the paper).

Table I: episodes of 8-10 s, targets 3.5-4.5 m, height-scan drift +-2.5 cm, centre-of-mass bias
x +-15 cm, y +-5 cm, z -10..+20 cm; the reward table's "S2"/"BB" overrides plus the "BB" torque terms
(torque penalty -2e-5; torque limit at 0.8 of the drive limit, weight -0.5).

Three measured departures from the paper, review episodes, no curiosity after arrival and a
demotion margin (`common.keep_the_lower_levels`, as Stones-2Rows'). Resumed side by side from 799
for 22 minutes on an H200, the paper's settings climbed to levels 6-7 and lost the lower ones
(1209: 0.000 on levels 0 and 1, 0.086 mean over levels 0-6, 200 trials at 3.5 m), where with the
first two the run kept 0.505 on level 0 and 0.389 on the mean (1207; results/rev_h200.md). From
1207 with the margin beside a control for 15 minutes on an H100: 0.525 against 0.277 on the mean
(1400 and 1399; results/rev6_h100.md).
"""

from configs import common


def get_config(variants: str = "proposed"):
    config = common.specialist_config("balance_beams", episode_length=(8.0, 10.0),
                                      target_distance=(3.5, 4.5), num_iterations=3000,
                                      variants=variants)
    config.env.randomize.scan_drift.update(enabled=True, range=0.025)
    config.env.randomize.com_bias.update(enabled=True, x=(-0.15, 0.15), y=(-0.05, 0.05),
                                         z=(-0.1, 0.2))
    rewards = config.env.rewards
    common.s2_bb_rewards(rewards)
    rewards.torque.weight = -0.00002
    rewards.torque_limit.update(weight=-0.5, fraction=0.8)
    common.keep_the_lower_levels(config)
    return config
