#!/usr/bin/env bash
# On the GPU machine: short generalist trainings, one after another or (PARALLEL=1) all at once on
# the one GPU, each in its own workdir. What comes back from $OUT (at most 8 files): per run its log
# `$OUT/NAME.log` and, once it ended, `$OUT/NAME.tar` (metrics.jsonl and its last checkpoint, to resume
# or evaluate); while it runs, `$OUT/NAME.metrics.jsonl` is refreshed every 30 s, so metrics come
# back even if the call is cut short. Prints each run's mean over its last 20 iterations of what
# tells standing, falling and walking apart.
#   bash scripts/device_ab.sh MINUTES NAME "OVERRIDES" [NAME "OVERRIDES" ...]   (at most 4 runs)
#   PARALLEL=1 bash scripts/device_ab.sh 6 std05 "--config.ppo.init_noise_std=0.5" t50 "..."
# MINUTES: each run's training time (`run.time_limit_minutes`; compilation comes on top, ~1-2 min).
# CONFIG (optional): the config path, configs/se.py by default (configs/se.py:tiny for a CPU check).
# RESUME (optional): a checkpoints folder (e.g. checkpoints/generalist) every run resumes from,
# copied into its workdir; MINUTES then count from the resumed iteration.
set -uo pipefail
minutes=$1
shift
config=${CONFIG:-configs/se.py}
parallel=${PARALLEL:-0}
if (( $# / 2 > 4 )); then
  echo "at most 4 runs: each leaves 2 files and only 8 come back" >&2
  exit 2
fi
# The GPU machine installs the carried wheels; a CPU check runs with what is installed.
if [[ -d .whl ]] && command -v nvidia-smi >/dev/null; then
  source scripts/device_env.sh
else
  export PYTHONPATH=$PWD PYTHONUNBUFFERED=1
fi
gpu=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null || echo "no GPU")
work=${AB_WORK:-/tmp/ab}
mkdir -p "$work"
if (( parallel )); then
  # Each process gets its share of the GPU's memory instead of JAX's default 75 %.
  export XLA_PYTHON_CLIENT_MEM_FRACTION=$(python3 -c "print(round(0.9 / $(( $# / 2 )), 2))")
fi

train() {  # NAME OVERRIDES
  local name=$1 overrides=$2
  echo "== $name on $gpu, $(date -u +%FT%TZ): $overrides" | tee "$OUT/$name.log"
  if [[ -n ${RESUME:-} && ! -d $work/$name/checkpoints ]]; then
    mkdir -p "$work/$name" && cp -r "$RESUME" "$work/$name/checkpoints"
  fi
  # shellcheck disable=SC2086  # the overrides are separate words
  timeout -s TERM $(( ${minutes%.*} * 60 + 180 )) python3 run_generalist.py --config "$config" \
    --config.run.time_limit_minutes="$minutes" --config.run.save_every=100000 $overrides \
    --workdir "$work/$name" >>"$OUT/$name.log" 2>&1
  # Only the newest checkpoint (~10 MB): each file that comes back is at most 16 MiB.
  local latest
  latest=$(ls "$work/$name/checkpoints" 2>/dev/null | grep -E '^[0-9]+$' | sort -n | tail -n 1)
  tar -cf "$OUT/$name.tar" -C "$work" "$name/metrics.jsonl" ${latest:+"$name/checkpoints/$latest"} \
    && rm -f "$OUT/$name.metrics.jsonl"
  grep -E "^it " "$OUT/$name.log" | tail -n 1 | cut -c1-300
}

copy_metrics() {  # keeps $OUT/NAME.metrics.jsonl fresh while the runs go
  while sleep 30; do
    for metrics in "$work"/*/metrics.jsonl; do
      [[ -f $metrics ]] || continue
      name=$(basename "$(dirname "$metrics")")
      [[ -f $OUT/$name.tar ]] || cp "$metrics" "$OUT/$name.metrics.jsonl"
    done
  done
}
copy_metrics &
copier=$!

pids=()
while (( $# >= 2 )); do
  if (( parallel )); then
    train "$1" "$2" &
    pids+=($!)
  else
    train "$1" "$2"
  fi
  shift 2
done
(( ${#pids[@]} )) && wait "${pids[@]}"
kill "$copier" 2>/dev/null

python3 scripts/arm_summary.py "$work"
