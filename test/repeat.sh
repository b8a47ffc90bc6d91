#!/usr/bin/env bash
# `make test-repeat N=5`: is `make test` deterministic on a fresh machine under load?
#
# Clones this repository's committed HEAD (uncommitted edits are not in the clone) into a
# fresh temp dir, keeps one core busy with a CPU hog for the whole run, and runs `make test`
# there N times (the first run also builds the clone's .venv from requirements.txt). Prints
# one line per run and a final "K of N passed"; kills the hog; exits 1 if any run failed.
# Logs stay in the temp dir when a run fails (its path is printed), else the dir is removed.
set -euo pipefail

runs="${1:-5}"
if ! [[ "$runs" =~ ^[1-9][0-9]*$ ]]; then
    echo "usage: $0 N   (N >= 1 runs of make test)" >&2
    exit 2
fi
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="$(mktemp -d "${TMPDIR:-/tmp}/mobman_repeat_XXXXXX")"
hog=""

cleanup() {
    if [[ -n "$hog" ]] && kill -0 "$hog" 2>/dev/null; then
        kill "$hog" 2>/dev/null || true
        wait "$hog" 2>/dev/null || true
    fi
}
trap cleanup EXIT
trap 'echo "interrupted" >&2; exit 130' INT TERM

git clone --quiet "$repo" "$work/mobman_ros"
commit="$(git -C "$work/mobman_ros" rev-parse --short HEAD)"
python3 -c 'while True: pass' &  # the CPU hog: one core busy, for the whole run
hog=$!
echo "test-repeat: $runs run(s) of make test on a fresh clone of $commit in $work," \
    "CPU hog pid $hog, $(nproc) cores"

passed=0
for k in $(seq 1 "$runs"); do
    log="$work/run_$k.log"
    started=$(date +%s)
    if (cd "$work/mobman_ros" && make test) >"$log" 2>&1; then
        passed=$((passed + 1))
        result="passed"
    else
        result="FAILED"
    fi
    summary="$(grep -E '[0-9]+ (passed|failed)' "$log" | tail -1 || true)"
    echo "run $k of $runs: $result in $(( $(date +%s) - started )) s (${summary//=/}) log $log"
done
cleanup
hog=""
echo "$passed of $runs passed"
if [[ "$passed" -ne "$runs" ]]; then
    echo "logs kept in $work" >&2
    exit 1
fi
rm -rf "$work"
