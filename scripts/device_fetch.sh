#!/usr/bin/env bash
# On the GPU machine: copy a background run's log, metrics and latest checkpoint under $OUT, the
# checkpoint as a tar split into parts of at most 15 MB (the device tool returns files <= 16 MB).
#   bash scripts/device_fetch.sh WORKDIR LOGFILE
set -euo pipefail
workdir=$1 log=$2
cp "$log" "$OUT/train.log"
cp "$workdir/metrics.jsonl" "$OUT/metrics.jsonl"
latest=$(ls "$workdir/checkpoints" | grep -E '^[0-9]+$' | sort -n | tail -1)
tar -C "$workdir/checkpoints" -cf - "$latest" | split -b 15m - "$OUT/ckpt_${latest}.tar.part-"
ls -la "$OUT"
