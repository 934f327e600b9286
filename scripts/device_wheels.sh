#!/usr/bin/env bash
# Here (not on the GPU machine): downloads into .whl/ the wheels the GPU machine lacks, for its
# Python 3.12 (device README: "a Python package missing there can travel as wheels"), then drops
# from MuJoCo's and MJX's wheels what the machine never loads (scripts/slim_wheels.py): 35 MB -> 13 MB
# of the 64 MiB a call carries.
# The GPU machine has jax, flax, optax, orbax, numpy, scipy, etils, absl, protobuf and pyyaml;
# these are the rest of requirements.txt's imports, at requirements.txt's versions. A fresh
# checkout lacks .whl/ (it is git-ignored): run this once, then carry ".whl" in each device call
# and start its command with `source scripts/device_env.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
grep -qx '/.whl/' .git/info/exclude 2>/dev/null || { mkdir -p .git/info; echo /.whl/ >> .git/info/exclude; }
pin() { grep -iE "^$1==" requirements.txt | head -n 1; }
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
  --platform manylinux2014_x86_64 --platform manylinux1_x86_64 -d .whl \
  "$(pin mujoco)" "$(pin mujoco-mjx)" "$(pin brax)" "$(pin ml-collections)" "$(pin tensorboardX)" \
  trimesh jaxopt
python3 scripts/slim_wheels.py .whl/mujoco-*.whl .whl/mujoco_mjx-*.whl
ls -1 .whl && du -sh .whl
