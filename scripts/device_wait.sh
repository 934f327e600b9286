#!/usr/bin/env bash
# On the GPU machine: follow a background run (device_train.sh) for up to SECONDS, printing its
# latest log line every 30 s, and return early once it has ended. The machine is given back soon
# after a call returns, so a call that waits keeps it (and the run) alive.
#   bash scripts/device_wait.sh LOGFILE SECONDS
set -uo pipefail
log=$1 seconds=$2
end=$((SECONDS + seconds))
while (( SECONDS < end )); do
  sleep $(( end - SECONDS < 30 ? end - SECONDS : 30 ))
  tail -n 1 "$log" | cut -c1-300
  # [r]: a pattern that does not match this script's own command line
  pgrep -f 'python3 [r]un_(generalist|specialist)' >/dev/null || { echo "run ended"; break; }
done
