#!/usr/bin/env bash
# README's test command, ROUNDS times in a row, while every core is kept busy by other processes
# (one busy loop more than the cores), as issue 15 asks. Prints one line per round and exits
# non-zero if any round failed. Usage: tools/test_under_load.sh [ROUNDS] [pytest args...]
# Logs: runs/under-load/round-<k>.txt
set -uo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-3}"
shift || true
extra=("$@")
python="${PYTHON:-python}"
mkdir -p runs/under-load
hogs=()
n=$(( $(nproc) + 1 ))
for _ in $(seq "$n"); do
    "$python" -c "while 1: pass" &
    hogs+=($!)
done
trap 'kill "${hogs[@]}" 2>/dev/null' EXIT
echo "$n busy loops on $(nproc) cores: pids ${hogs[*]}"
failed=0
for k in $(seq "$rounds"); do
    log="runs/under-load/round-$k.txt"
    start=$(date +%s)
    if ruff check . >"$log" 2>&1 && ruff format --check . >>"$log" 2>&1 \
        && "$python" -m pytest -q -m "not hardware" -p no:cacheprovider "${extra[@]}" >>"$log" 2>&1; then
        status=passed
    else
        status=FAILED
        failed=1
    fi
    echo "round $k: $status in $(( $(date +%s) - start )) s, load $(cut -d' ' -f1-3 /proc/loadavg): $(tail -n 1 "$log")"
done
exit "$failed"
