#!/usr/bin/env bash
# The long runs of issues 38 and 40 in the order the project takes them, split into two lanes of
# single-threaded runs (one lane per core). Every step is resumable and skips what is finished:
# a run's tables are kept under results/ as soon as it finishes (commit them), and a fresh
# checkout takes finished runs back from there instead of training them again. Start both lanes
# in the background at the beginning of a session and commit results/ as runs finish:
#   BIN=target/clean/infoasym-<commit> nohup nice -n 19 tasks/experiments/lanes.sh a > logs/lane-a.log 2>&1 &
#   BIN=target/clean/infoasym-<commit> nohup nice -n 19 tasks/experiments/lanes.sh b > logs/lane-b.log 2>&1 &
# (BIN: a binary built from a clean commit, copied aside so that rebuilding does not change it.)
# Lane a: R1 (r1_moving_target.toml, its ablation r1_old_policy.toml, then both reports), D0
# (the V-trace target-KL pilot), V1 (the vision corridor at 32 x 32).
# Lane b: R2 (r2_go_to_3.toml), V2 (vision foraging at 32 x 32).
set -euo pipefail
cd "$(dirname "$0")/../.."
export BIN=${BIN:-target/release/infoasym}
export RAYON_NUM_THREADS=1
E=tasks/experiments
case ${1:?usage: $0 a|b} in
  a)
    "$E/transfer/r1_run.sh" arm learned-proprio-kl2 0 1 2 3 4 5 6 7 8 9
    "$E/transfer/r1_run.sh" arm old-policy 0 1 2 3 4
    "$E/transfer/r1_run.sh" report
    "$BIN" vtrace compare "$E/vtrace/d0_pilot_target_kl.toml" --out runs/d0 --results results/d0
    INFOASYM=$BIN "$E/vision/run.sh" v1_corridor_32 ;;
  b)
    "$BIN" compare "$E/transfer/r2_go_to_3.toml" --jobs 1 --out runs/r2_go_to_3 --results results/r2_go_to_3 \
      --figures docs/figures
    INFOASYM=$BIN "$E/vision/run.sh" v2_forage_32 ;;
  *) echo "lanes: a or b" >&2; exit 2 ;;
esac
