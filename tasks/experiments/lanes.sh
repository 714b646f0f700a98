#!/usr/bin/env bash
# The long runs still to do for issue 40, split into two lanes of single-threaded runs (one lane
# per core). Every step is resumable and skips what is finished: a run's tables are kept under
# results/ as soon as it finishes (commit them), and a fresh checkout takes finished runs back
# from there instead of training them again. A run cut off by the end of a session resumes from
# its last checkpoint (every 10 rounds for the vision runs) when the next session finds the same
# checkout with its run folders (run folders are not committed, so a fresh clone starts such a run
# again); start both lanes at the beginning of a session, with the same BIN as before:
#   BIN=target/clean/infoasym-<commit> nohup nice -n 19 tasks/experiments/lanes.sh a > logs/lane-a.log 2>&1 &
#   BIN=target/clean/infoasym-<commit> nohup nice -n 19 tasks/experiments/lanes.sh b > logs/lane-b.log 2>&1 &
# (BIN: a binary built from a clean commit, copied aside so that rebuilding does not change it.)
# Both lanes: what is left of D1 (the DMLab-style comparison, vtrace/d1_explore_goals_648.toml;
# each lane its own seeds, both arms of a seed), then V1 (vision corridor at 32 x 32) and V2
# (vision foraging at 32 x 32) from one shared, seed-major list each: a run is claimed before it
# is trained (train_runs.sh), so the two lanes never train the same run. Then the reports.
# Issue 38's R1 and R2 are done (results/r1_*, results/r2_go_to_3).
# Costs on one core: a D1 run ≈ 17 min; a vision run ≈ 1.6 h on an AVX2 VM, ≈ 40 min on AVX-512.
set -euo pipefail
cd "$(dirname "$0")/../.."
export BIN=${BIN:-target/release/infoasym}
export RAYON_NUM_THREADS=1
E=tasks/experiments
seed_major() { local seeds=$1; shift; for s in $seeds; do for v in "$@"; do echo "$v-seed$s"; done; done; }
case ${1:?usage: $0 a|b} in
  a) d1_seeds=0,2,3 ;;
  b) d1_seeds=1,4 ;;
  *) echo "lanes: a or b" >&2; exit 2 ;;
esac
"$BIN" vtrace compare "$E/vtrace/d1_explore_goals_648.toml" --seeds "$d1_seeds" --out runs/d1 \
  --results results/d1 --figures docs/figures
"$E/train_runs.sh" "$E/vision/v1_corridor_32.toml" runs/vision_v1_corridor_32 results/vision_v1_corridor_32 \
  $(seed_major "0 1 2 3 4" baseline learned-proprio-kl2 gtt-frozen)
"$E/train_runs.sh" "$E/vision/v2_forage_32.toml" runs/vision_v2_forage_32 results/vision_v2_forage_32 \
  $(seed_major "0 1 2 3 4" baseline learned-proprio-kl2 gtt-frozen)
for c in v1_corridor_32 v2_forage_32; do
  "$BIN" compare "$E/vision/$c.toml" --report-only --out "runs/vision_$c" --results "results/vision_$c" \
    --figures docs/figures
done
