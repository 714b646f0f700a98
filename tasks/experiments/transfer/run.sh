#!/usr/bin/env bash
# The transfer protocol (issue 23), every stage in order, resumable: rerun it after a kill or in a
# new session and each comparison picks up its runs where their checkpoints left them (finished
# runs are not retrained). Each comparison keeps its tables and summary under results/<name> and
# its figures under docs/figures. Runs two single-threaded training processes at a time.
#   tasks/experiments/transfer/run.sh [comparison ...]   (default: all, in order)
set -euo pipefail
cd "$(dirname "$0")/../../.."
BIN=${INFOASYM:-target/release/infoasym}
[ -x "$BIN" ] || cargo build --release -j2 --bin infoasym
export RAYON_NUM_THREADS=1
stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(a_kl_sweep a_entropy_sweep a_update_ratio b_positive_control a_finetune c_go_to_3)
for c in "${stages[@]}"; do
  echo "=== $c $(date -u +%FT%TZ)"
  "$BIN" compare "tasks/experiments/transfer/$c.toml" --jobs 2 --out "runs/$c" \
    --results "results/$c" --figures docs/figures
done
