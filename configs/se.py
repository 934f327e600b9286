"""The generalist on Stones-Everywhere (10 levels), the paper's proposed method.

Variants (`configs/se.py:VARIANT[,VARIANT]`): `no_curriculum`, `no_curiosity`, `no_augmentation`,
`velocity` (w/o navigation), `tiny` (a CPU-sized run).
"""

from configs import common


def get_config(variants: str = "proposed"):
    return common.apply_variants(common.base_config("navigation"), variants)
