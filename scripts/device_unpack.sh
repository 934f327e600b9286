#!/usr/bin/env bash
# Here, after a `run` whose command ended with device_fetch.sh: put the fetched log, metrics and
# checkpoint into a run directory (the checkpoint's parts are joined and unpacked).
#   bash scripts/device_unpack.sh FILES_AT RUN_DIR
set -euo pipefail
from=$1 run=$2
mkdir -p "$run/checkpoints"
cp "$from/train.log" "$from/metrics.jsonl" "$run/"
for first in "$from"/ckpt_*.tar.part-aa; do
  prefix=${first%aa}
  cat "$prefix"* | tar -C "$run/checkpoints" -xf -
done
ls "$run/checkpoints"
