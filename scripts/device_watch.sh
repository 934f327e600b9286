#!/usr/bin/env bash
# On the GPU machine: follow a background training run for SECONDS (or until it ends), then bring
# back what resumes it: `$OUT/NAME.tar` (metrics.jsonl and the newest checkpoint, ~10 MB) and
# `$OUT/NAME.log`. One run, trained across several device calls without recompiling:
#   call 1: source scripts/device_env.sh
#           setsid nohup python3 run_generalist.py ... --workdir W/NAME >W/NAME.log 2>&1 &
#           bash scripts/device_watch.sh 540 W/NAME
#   call 2, 3 (while the machine is warm): bash scripts/device_watch.sh 560 W/NAME
# Every call leaves a resumable checkpoint with this machine even if the next never comes
# (set `run.save_every` so that one is written between calls). Keep W outside the repository
# (e.g. `cp -r ab_carry/NAME /tmp/runs/` in call 1): each call copies the working tree anew, and
# the second call of 2026-12-15 removed a git-ignored metrics.jsonl and log under the repository
# while the run kept writing to them.
set -uo pipefail
seconds=$1
workdir=${2%/}
name=$(basename "$workdir")
log=$workdir.log
deadline=$(( SECONDS + seconds ))
running() { pgrep -f -- "--workdir $workdir" >/dev/null; }
shown=0
while (( SECONDS < deadline )) && running; do
  sleep $(( deadline - SECONDS < 60 ? (deadline - SECONDS > 0 ? deadline - SECONDS : 1) : 60 ))
  # The progress lines written since the last look (the first look shows the last two).
  lines=$(grep -cE "^it " "$log" 2>/dev/null) || lines=0
  (( lines > shown )) && grep -E "^it " "$log" | tail -n $(( shown ? lines - shown : 2 )) | cut -c1-240
  shown=$lines
done
running && echo "== still training at $(date -u +%TZ)" || { echo "== ended:"; tail -n 5 "$log"; }
latest=$(ls "$workdir/checkpoints" 2>/dev/null | grep -E '^[0-9]+$' | sort -n | tail -n 1)
tar -cf "$OUT/$name.tar" -C "$(dirname "$workdir")" "$name/metrics.jsonl" \
  ${latest:+"$name/checkpoints/$latest"}
cp "$log" "$OUT/$name.log"
echo "== brought back checkpoint ${latest:-none}"
