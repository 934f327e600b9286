"""ANYmal D constants: names in one order, the default pose, limits and the mirror maps.

Everything that depends on the robot's layout lives here once; the env, the symmetry augmentation
and the tests read it from here. Joint order is leg-major, `LF, RF, LH, RH` and per leg
`HAA, HFE, KFE`, which is also the actuator order in `assets/anymal_d.xml`.
"""

from __future__ import annotations

import pathlib

import numpy as np

XML_PATH = pathlib.Path(__file__).parent / "assets" / "anymal_d.xml"

LEGS = ("LF", "RF", "LH", "RH")
JOINT_KINDS = ("HAA", "HFE", "KFE")
JOINT_NAMES = tuple(f"{leg}_{kind}" for leg in LEGS for kind in JOINT_KINDS)
NUM_JOINTS = len(JOINT_NAMES)

FOOT_GEOMS = tuple(f"{leg}_FOOT" for leg in LEGS)
FOOT_SITES = tuple(f"{leg}_FOOT_site" for leg in LEGS)
KNEE_GEOMS = tuple(f"{leg}_KNEE" for leg in LEGS)
SHANK_GEOMS = tuple(f"{leg}_SHANK" for leg in LEGS)  # capsules on the shank tubes
FOOT_RADIUS = 0.031455  # m, from the URDF

# Probe sites (size = radius) tested against the terrain height: see the comment in the MJCF.
BASE_PROBES = tuple(f"base_probe{i}" for i in range(9))
THIGH_PROBES = tuple(f"{leg}_THIGH_probe{i}" for leg in LEGS for i in range(2))
SHANK_PROBES = tuple(f"{leg}_KNEE_probe" for leg in LEGS) + tuple(
    f"{leg}_SHANK_probe{i}" for leg in LEGS for i in range(2))

TOTAL_MASS = 51.5  # kg, from ../shared/robot/anymal_d_lumped.txt

# ETH's default standing pose (Isaac Lab / legged_gym ANYmal configs).
_DEFAULT_BY_KIND = {
    "F": {"HAA": 0.0, "HFE": 0.4, "KFE": -0.8},
    "H": {"HAA": 0.0, "HFE": -0.4, "KFE": 0.8},
}
DEFAULT_JOINT_POS = np.array(
    [_DEFAULT_BY_KIND[leg[1]][kind] for leg in LEGS for kind in JOINT_KINDS], dtype=np.float32)
DEFAULT_BASE_HEIGHT = 0.6  # m, init height of the ETH configs
# Bottom of each foot sphere below the base origin at the default pose (lumped table, checked in tests).
DEFAULT_FOOT_DEPTH = 0.5885

EFFORT_LIMIT = 80.0  # N m, the drives' torque limit
VELOCITY_LIMIT = 7.5  # rad/s, ETH's config; the paper's joint velocity limit reward uses it
URDF_VELOCITY_LIMIT = 8.5  # rad/s
# ANYdrive 3 as a DC motor (Isaac Lab's ANYDRIVE_3_SIMPLE_ACTUATOR_CFG): the torque available in the
# direction of motion falls linearly from SATURATION_EFFORT at rest to 0 at VELOCITY_LIMIT.
SATURATION_EFFORT = 120.0  # N m


def drive_torque(desired, joint_vel):
    """Clips desired joint torques [..., 12] to the drives' torque-speed curve and effort limit."""
    import jax.numpy as jnp

    upper = jnp.clip(SATURATION_EFFORT * (1.0 - joint_vel / VELOCITY_LIMIT), 0.0, EFFORT_LIMIT)
    lower = jnp.clip(SATURATION_EFFORT * (-1.0 - joint_vel / VELOCITY_LIMIT), -EFFORT_LIMIT, 0.0)
    return jnp.clip(desired, lower, upper)

# --- Mirror maps -----------------------------------------------------------------------------------
# A mirror of joint-space vectors is `x_mirrored = sign * x[perm]`.
# Left-right (reflection y -> -y): LF<->RF, LH<->RH. A rotation about x (HAA) changes sign, a rotation
# about y (HFE, KFE) keeps it: angular quantities are axial vectors, w' = det(R) R w = (-wx, wy, -wz).
# Front-back (reflection x -> -x): LF<->LH, RF<->RH; HAA keeps its sign, HFE and KFE change sign.


def _leg_permutation(leg_map: dict[str, str]) -> np.ndarray:
    return np.array([LEGS.index(leg_map[leg]) * 3 + k for leg in LEGS for k in range(3)])


MIRROR_LR_PERM = _leg_permutation({"LF": "RF", "RF": "LF", "LH": "RH", "RH": "LH"})
MIRROR_LR_SIGN = np.tile(np.array([-1.0, 1.0, 1.0], dtype=np.float32), 4)
MIRROR_FB_PERM = _leg_permutation({"LF": "LH", "LH": "LF", "RF": "RH", "RH": "RF"})
MIRROR_FB_SIGN = np.tile(np.array([1.0, -1.0, -1.0], dtype=np.float32), 4)
# Foot (leg) order permutations, for per-foot quantities such as contact flags.
MIRROR_LR_FEET = MIRROR_LR_PERM[::3] // 3
MIRROR_FB_FEET = MIRROR_FB_PERM[::3] // 3
# Cartesian vectors (linear velocity, gravity, positions) and axial vectors (angular velocity).
MIRROR_LR_VECTOR = np.array([1.0, -1.0, 1.0], dtype=np.float32)
MIRROR_FB_VECTOR = np.array([-1.0, 1.0, 1.0], dtype=np.float32)
MIRROR_LR_AXIAL = np.array([-1.0, 1.0, -1.0], dtype=np.float32)
MIRROR_FB_AXIAL = np.array([1.0, -1.0, -1.0], dtype=np.float32)
