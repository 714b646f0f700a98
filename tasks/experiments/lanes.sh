#!/usr/bin/env bash
# The long runs still to do for issue 40, in two lanes of single-threaded runs (one lane per
# core): V1 (vision corridor at 32 x 32, vision/v1_corridor_32.toml), then V1b's one new arm (V1
# with a baseline whose policy head stays responsive, vision/v1b_corridor_32_head_penalty.toml;
# it shares V1's run folder and runs), then V2 (vision foraging at 32 x 32, vision/v2_forage_32.toml),
# each from one shared, seed-major list: a run is claimed before it is trained (train_runs.sh),
# so the two lanes never train the same run.
# Every step is resumable and skips what is finished: a run's tables are kept under results/ as
# soon as it finishes (commit them), and a fresh checkout takes finished runs back from there
# instead of training them again. A run cut off by the end of a session resumes from its last
# checkpoint (every 10 rounds for the vision runs) when the next session finds the same checkout
# with its run folders (run folders are not committed, so a fresh clone starts such a run again).
# Two binaries, each built from a clean commit and copied aside so that rebuilding does not change
# them: V1_BIN trains V1 (all of V1's runs: target/clean/infoasym-c0d9cf1, the binary of D0 and D1
# too); BIN trains V1b and V2, whose specs use `head_penalty`, which c0d9cf1 does not read (built
# from the commit that added V1b; with head_penalty off its numbers are c0d9cf1's: a 2400-step V1
# baseline run gave byte-identical metrics and evaluations). Start both lanes at the beginning of
# a session:
#   BIN=target/clean/infoasym-<commit> nohup nice -n 19 tasks/experiments/lanes.sh a > logs/lane-a.log 2>&1 &
#   BIN=target/clean/infoasym-<commit> nohup nice -n 19 tasks/experiments/lanes.sh b > logs/lane-b.log 2>&1 &
# `tasks/experiments/lanes.sh status` says where each run stands. Bash reads a running script
# from its file as it goes: to change this file (or train_runs.sh) while lanes run, write the new
# text to another file and `mv` it over (git does that too), never edit it in place.
# The reports are written by the current build, not BIN (report code moves on; training does not):
#   cargo run --release -- compare tasks/experiments/vision/v1_corridor_32.toml --report-only \
#     --out runs/vision_v1_corridor_32 --results results/vision_v1_corridor_32 --figures docs/figures
# (V1b: the same --out, --results results/vision_v1b_corridor_32_head_penalty; V2: v2_forage_32
# into runs/ and results/vision_v2_forage_32, and v2_forage_32_against_baseline.toml, which trains
# nothing, with V2's --out and --results results/vision_v2_forage_32_against_baseline). D1
# (vtrace/d1_explore_goals_648.toml) is done: results/d1.
# Cost on one core: a vision run ≈ 1.5 h on an AVX2 VM, ≈ 40 min on AVX-512.
set -euo pipefail
cd "$(dirname "$0")/../.."
V1_BIN=${V1_BIN:-target/clean/infoasym-c0d9cf1}
BIN=${BIN:-}
export RAYON_NUM_THREADS=1
export MIMALLOC_PURGE_DELAY=${MIMALLOC_PURGE_DELAY:--1}  # as train_runs.sh says
E=tasks/experiments
seed_major() { local seeds=$1; shift; for s in $seeds; do for v in "$@"; do echo "$v-seed$s"; done; done; }
# The three lists, each seed-major: (spec, run folder, results folder, runs).
V1=("$E/vision/v1_corridor_32.toml" runs/vision_v1_corridor_32 results/vision_v1_corridor_32
  $(seed_major "0 1 2 3 4" baseline learned-proprio-kl2 gtt-frozen))
V1B=("$E/vision/v1b_corridor_32_head_penalty.toml" runs/vision_v1_corridor_32 results/vision_v1_corridor_32
  $(seed_major "0 1 2 3 4" baseline-hp))
V2=("$E/vision/v2_forage_32.toml" runs/vision_v2_forage_32 results/vision_v2_forage_32
  $(seed_major "0 1 2 3 4" baseline-hp baseline learned-proprio-kl2 gtt-frozen))
# As train_runs.sh reads a run's run.json.
finished() { python3 -c "import json,sys; sys.exit(0 if json.load(open('$1/run.json')).get('finished') else 1)" 2>/dev/null; }
# `lanes.sh status`: where every run of the three lists stands (kept under results/, training
# with its env steps so far and its lane's pid, cut off with a checkpoint, or still to do); it
# reads files only and trains nothing.
status() {
  local spec=$1 out=$2 kept=$3 run dir pid steps total state
  shift 3
  for run in "$@"; do
    dir=$out/$run
    total=$(sed -n 's/^total_env_steps = //p' "$out/${run%-seed*}.toml" 2>/dev/null || true)
    steps=$(tail -n 1 "$dir/metrics.csv" 2>/dev/null | cut -d, -f2 || true)
    pid=$(cat "$out/.claim-$run/pid" 2>/dev/null || true)
    if finished "$kept/$run"; then
      state="kept in $kept"
    elif [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
      state="training: ${steps:-0} of ${total:-?} env steps (lane pid $pid)"
    elif [ -f "$dir/checkpoint.bin" ]; then
      state="cut off at ${steps:-?} of ${total:-?} env steps; resumes from its checkpoint"
    else
      state="to do"
    fi
    printf '%-28s %-36s %s\n' "$(basename "$spec" .toml)" "$run" "$state"
  done
}
case ${1:?usage: $0 a|b|status} in
  a | b) ;;
  status)
    status "${V1[@]}"
    status "${V1B[@]}"
    status "${V2[@]}"
    exit 0
    ;;
  *) echo "lanes: a, b or status" >&2; exit 2 ;;
esac
[ -n "$BIN" ] || { echo "lanes: BIN: the clean build that trains V1b and V2 (see the header)" >&2; exit 2; }
[ "$V1_BIN" != "$BIN" ] || { echo "lanes: V1_BIN and BIN are the same binary; V1 is trained by c0d9cf1's" >&2; exit 2; }
BIN=$V1_BIN "$E/train_runs.sh" "${V1[@]}"
BIN=$BIN "$E/train_runs.sh" "${V1B[@]}"
BIN=$BIN "$E/train_runs.sh" "${V2[@]}"
