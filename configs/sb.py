"""Specialist on Stepping-Beams, finetuned from the generalist (1000 iterations in the paper).

Table I: episodes of 5-7 s, targets 2.5-4.0 m; the generalist's reward weights (the table marks no
"SB" overrides).
"""

from configs import common


def get_config(variants: str = "proposed"):
    return common.specialist_config("stepping_beams", episode_length=(5.0, 7.0),
                                    target_distance=(2.5, 4.0), num_iterations=1000,
                                    variants=variants)
