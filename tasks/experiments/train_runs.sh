#!/usr/bin/env bash
# Train the named runs of one comparison, one after another, each as `infoasym train` on the
# variant spec `compare` resolves (what `compare --jobs N` runs in its child processes, so a run
# is the same whichever way it was started: deterministic given its seed). Lanes on other cores
# may work through the same list at the same time: each run is claimed before it is trained (a
# folder beside the run naming the claiming process, made under a lock), so no run is trained
# twice, and a claim whose process has died is taken over. A run with a checkpoint resumes from
# it; a finished run is kept under RESULTS (run.json, eval.csv, metrics.csv; commit them) and a
# run kept there is not trained again in a fresh checkout. Report with `compare --report-only`.
#   tasks/experiments/train_runs.sh SPEC OUT RESULTS VARIANT-seedS ...
# e.g. tasks/experiments/train_runs.sh tasks/experiments/transfer/r2_go_to_3.toml runs/r2_go_to_3 \
#        results/r2_go_to_3 baseline-seed3 gtt-frozen-seed4
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release/infoasym}
export RAYON_NUM_THREADS=1
# Freed memory stays committed (what the binary sets for itself since d46c76b; a BIN built
# before it, such as issue 40's c0d9cf1, reads it from here): a vision run's page faults fall
# from ~370 k to ~1 k per 1800 steps, its numbers unchanged (docs/measurements.md, 2026-12-24).
export MIMALLOC_PURGE_DELAY=${MIMALLOC_PURGE_DELAY:--1}
spec=${1:?usage: $0 SPEC OUT RESULTS VARIANT-seedS ...}
out=${2:?an output folder}
kept=${3:?a results folder}
shift 3
finished() { python3 -c "import json,sys; sys.exit(0 if json.load(open('$1/run.json')).get('finished') else 1)" 2>/dev/null; }
keep() {
  mkdir -p "$kept/$2"
  for f in run.json eval.csv metrics.csv; do
    [ -f "$1/$f" ] && cp "$1/$f" "$kept/$2/$f.tmp" && mv "$kept/$2/$f.tmp" "$kept/$2/$f"
  done
}
# A claim is a folder beside the run naming the claiming process. Claims are made and dead
# processes' claims taken over under one lock (flock), so lanes started at the same moment never
# both take over the same stale claim.
claim() {
  local c=$out/.claim-$1
  (
    flock 9
    local pid
    pid=$(cat "$c/pid" 2>/dev/null || true)
    if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then exit 1; fi
    mkdir -p "$c"
    echo $$ > "$c/pid"
  ) 9> "$out/.claims.lock"
}
mkdir -p "$out"
# The resolved variant specs (`<variant>.toml`), written as `compare` writes them.
"$BIN" compare "$spec" --report-only --out "$out" > /dev/null
for run in "$@"; do
  variant=${run%-seed*}
  seed=${run##*-seed}
  dir=$out/$run
  [ -f "$out/$variant.toml" ] || { echo "no variant $variant in $spec" >&2; exit 2; }
  finished "$kept/$run" && continue
  claim "$run" || continue
  if ! finished "$dir"; then
    resume=
    [ -f "$dir/checkpoint.bin" ] && resume=--resume
    echo "=== $dir $(date -u +%FT%TZ) $resume"
    "$BIN" train "$out/$variant.toml" --seed "$seed" --out "$dir" $resume > "$dir.log" 2>&1
  fi
  keep "$dir" "$run"
done
