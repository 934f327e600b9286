#!/usr/bin/env bash
# On the GPU machine: install the carried wheels (.whl/, see the device README) and start a run
# script in the background, so the call returns while it trains; fetch with device_fetch.sh.
#   RESUME_FROM=checkpoints/generalist/checkpoints \
#   bash scripts/device_train.sh WORKDIR LOGFILE run_generalist.py --config configs/se.py ...
# RESUME_FROM (optional): a checkpoint directory brought along in the repo; the run resumes from
# its latest step (it is copied into WORKDIR/checkpoints when WORKDIR has none yet).
# To stop it early and save: pkill -TERM -f 'python3 [r]un_generalist' (a background job ignores
# SIGINT; the [r] keeps pkill from matching the shell that runs the command itself).
set -euo pipefail
workdir=$1 log=$2
shift 2
source scripts/device_env.sh
if [[ -n "${RESUME_FROM:-}" && ! -d "$workdir/checkpoints" ]]; then
  mkdir -p "$workdir"
  cp -r "$RESUME_FROM" "$workdir/checkpoints"
fi
nvidia-smi --query-gpu=name --format=csv,noheader | tee "$log"
setsid nohup python3 "$@" --workdir "$workdir" >>"$log" 2>&1 </dev/null &
echo "started pid $! -> $log"
