#!/usr/bin/env bash
# On the GPU machine: an A/B of generalist trainings side by side on the one GPU that outlives the
# device call starting it. device_ab.sh runs its arms inside one call; these run in the background
# (`setsid nohup`), so one call can start them after other work and later calls follow them.
#   call 1: bash scripts/device_arms.sh start MINUTES NAME "OVERRIDES" [NAME "OVERRIDES" ...]
#           bash scripts/device_arms.sh watch SECONDS NAME [NAME ...]
#   call 2 (while the machine is warm): bash scripts/device_arms.sh watch SECONDS NAME [NAME ...]
# `watch` follows every arm with device_watch.sh at once (each brings back `$OUT/NAME.tar`, the
# metrics and newest checkpoint, and `$OUT/NAME.log`), then prints each arm's mean over its last 20
# iterations. Arms live in /tmp/runs/NAME (AB_WORK), outside the repository that every call copies
# anew. RESUME (optional): a checkpoints folder each arm starts from, e.g. checkpoints/generalist.
# INIT (optional, instead of RESUME): a checkpoints folder each arm is initialised from by
# run_specialist.py --init (its iteration counter starts at 0; a predictor of other
# rnd.predictor_hidden_sizes starts fresh); a later `start` on the same arm resumes its workdir.
# CONFIG (optional): configs/se.py by default (configs/se.py:tiny for a CPU check).
# A generalist and a specialist side by side: two `start` calls, e.g.
#   RESUME=checkpoints/generalist ARM_MEM_FRACTION=0.45 bash scripts/device_arms.sh start 25 gen ""
#   INIT=checkpoints/generalist CONFIG=configs/bb.py ARM_MEM_FRACTION=0.45 bash scripts/device_arms.sh start 25 bb ""
set -uo pipefail
mode=$1 budget=$2
shift 2
work=${AB_WORK:-/tmp/runs}
mkdir -p "$work"
if [[ -d .whl ]] && command -v nvidia-smi >/dev/null; then
  source scripts/device_env.sh
else
  export PYTHONPATH=$PWD PYTHONUNBUFFERED=1
fi

case $mode in
  start)
    (( $# >= 2 && $# % 2 == 0 )) || { echo "start MINUTES NAME OVERRIDES [...]" >&2; exit 2; }
    # Each process gets its share of the GPU's memory instead of JAX's default 75 %; ARM_MEM_FRACTION
    # sets it for arms started by several `start` calls (e.g. 0.45 for two of one arm each).
    export XLA_PYTHON_CLIENT_MEM_FRACTION=${ARM_MEM_FRACTION:-$(python3 -c "print(round(0.9 / $(( $# / 2 )), 2))")}
    while (( $# >= 2 )); do
      name=$1 overrides=$2
      shift 2
      if [[ -n ${RESUME:-} && ! -d $work/$name/checkpoints ]]; then
        mkdir -p "$work/$name" && cp -r "$RESUME" "$work/$name/checkpoints"
      fi
      echo "== $name from $(date -u +%FT%TZ): $overrides" > "$work/$name.log"
      script=(run_generalist.py)
      [[ -n ${INIT:-} ]] && script=(run_specialist.py --init "$INIT")
      # shellcheck disable=SC2086  # the overrides are separate words
      setsid nohup python3 "${script[@]}" --config "${CONFIG:-configs/se.py}" \
        --config.run.time_limit_minutes="$budget" --config.run.save_every=25 $overrides \
        --workdir "$work/$name" >> "$work/$name.log" 2>&1 < /dev/null &
    done
    sleep 2
    ;;
  watch)
    (( $# >= 1 )) || { echo "watch SECONDS NAME [...]" >&2; exit 2; }
    for name in "$@"; do
      bash scripts/device_watch.sh "$budget" "$work/$name" > "$work/$name.watch" 2>&1 &
    done
    wait
    for name in "$@"; do
      echo "== $name"
      cat "$work/$name.watch"
    done
    python3 scripts/arm_summary.py "$work" "$@"
    ;;
  *)
    echo "mode must be start or watch, not $mode" >&2
    exit 2
    ;;
esac
