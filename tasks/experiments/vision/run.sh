#!/usr/bin/env bash
# The laptop-scale vision comparisons (issue 27), resumable: rerun after a kill or in a new
# session and each picks up its runs where their checkpoints left them. Tables and summaries go
# to results/vision_<name>, figures to docs/figures. One single-threaded training at a time by
# default (JOBS=2 for two).
#   tasks/experiments/vision/run.sh [comparison ...]   (default: quadruped_corridor quadruped_forage)
set -euo pipefail
cd "$(dirname "$0")/../../.."
BIN=${INFOASYM:-target/release/infoasym}
[ -x "$BIN" ] || cargo build --release -j2 --bin infoasym
export RAYON_NUM_THREADS=1
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(quadruped_corridor quadruped_forage)
for c in "${names[@]}"; do
  echo "=== $c $(date -u +%FT%TZ)"
  "$BIN" compare "tasks/experiments/vision/$c.toml" --jobs "${JOBS:-1}" --out "runs/vision_$c" \
    --results "results/vision_$c" --figures docs/figures
done
