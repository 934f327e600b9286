#!/usr/bin/env bash
# On the GPU machine: short generalist trainings one after another, each in the foreground with its
# workdir under $OUT, so that its metrics and checkpoint come back even if the call is cut short.
# Prints each run's mean over its last 20 iterations of what tells standing from walking.
#   bash scripts/device_ab.sh MINUTES NAME "OVERRIDES" [NAME "OVERRIDES" ...]
#   bash scripts/device_ab.sh 3 base "" dt_termination "--config.env.rewards.termination.per_second=True"
# MINUTES: each run's training time (`run.time_limit_minutes`; compilation comes on top, ~1 min).
# CONFIG (optional): the config path, configs/se.py by default (configs/se.py:tiny for a CPU check).
set -uo pipefail
minutes=$1
shift
config=${CONFIG:-configs/se.py}
if [[ -d .whl ]]; then  # the GPU machine; a CPU check runs with what is installed
  source scripts/device_env.sh
else
  export PYTHONPATH=$PWD PYTHONUNBUFFERED=1
fi
{ nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null || echo "no GPU"; } | tee "$OUT/gpu.txt"
while (( $# >= 2 )); do
  name=$1 overrides=$2
  shift 2
  echo "== $name: $overrides ($(date -u +%H:%M:%S))"
  # shellcheck disable=SC2086  # the overrides are separate words
  timeout -s TERM $(( ${minutes%.*} * 60 + 180 )) python3 run_generalist.py --config "$config" \
    --config.run.time_limit_minutes="$minutes" --config.run.save_every=1000 $overrides \
    --workdir "$OUT/$name" >"$OUT/$name.log" 2>&1
  grep -E "^it " "$OUT/$name.log" | tail -n 1 | cut -c1-300
done
python3 - "$OUT" <<'EOF'
import json, pathlib, sys
keys = ("episode/distance_ratio", "episode/success", "episode/fell", "episode/return", "action_std")
for metrics in sorted(pathlib.Path(sys.argv[1]).glob("*/metrics.jsonl")):
    rows = [json.loads(line) for line in metrics.read_text().splitlines() if line.strip()][-20:]
    means = {k.split("/")[-1]: sum(r.get(k, float("nan")) for r in rows) / max(len(rows), 1)
             for k in keys}
    print(f"{metrics.parent.name:>20} it {rows[-1]['iteration'] if rows else 0:>5} "
          + " ".join(f"{k} {v:.3f}" for k, v in means.items()))
EOF
