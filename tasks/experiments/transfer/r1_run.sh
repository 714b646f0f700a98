#!/usr/bin/env bash
# R1 (issue 38), resumable: rerun a lane after a kill or in a new session and each run picks up
# from its checkpoint (finished runs are kept). The lanes split R1's runs between two cores; each
# training run is single-threaded and deterministic given its seed, so how the runs are split
# does not change a result.
#   pilot     r1_pilot_baseline.toml (2 pilot seeds x 4 entropy baselines x 50k)
#   arm V S.. train variant V of r1_moving_target.toml / r1_old_policy.toml / r1_head_penalty.toml
#             on seeds S.. into runs/r1 (the comparisons share that folder: learned-proprio-kl2's
#             seeds 0-4 are R1's and the ablation's; baseline's seeds 0-9 are R1's and R1-hp's)
#   report    the three comparisons' reports, results and figures
# R1-hp's baseline-hp arm reads `head_penalty`, which b0d41c4 (R1's binary) does not: train it with
# BIN=target/clean/infoasym-a20423b (see r1_head_penalty.toml's header).
# Each run's tables are kept under results/ as soon as it finishes (commit them): a fresh checkout
# takes finished runs back from there instead of training them again.
#   tasks/experiments/transfer/r1_run.sh pilot | arm learned-proprio-kl2 0 1 2 ... | report
set -euo pipefail
cd "$(dirname "$0")/../../.."
BIN=${BIN:-target/release/infoasym}
export RAYON_NUM_THREADS=1
E=tasks/experiments/transfer
OUT=runs/r1
finished() { python3 -c "import json,sys; sys.exit(0 if json.load(open('$1/run.json')).get('finished') else 1)" 2>/dev/null; }
# Where a finished run's tables are kept (committed, so a fresh checkout does not train it again):
# the ablation's and R1-hp's own arms under their comparisons' results, every other arm under R1's.
kept_dir() {
  case $1 in
    old-policy) echo results/r1_old_policy ;;
    baseline-hp) echo results/r1_head_penalty ;;
    *) echo results/r1_moving_target ;;
  esac
}
keep() { mkdir -p "$2/$(basename "$1")"; for f in run.json eval.csv metrics.csv; do [ -f "$1/$f" ] && cp "$1/$f" "$2/$(basename "$1")/$f.tmp" && mv "$2/$(basename "$1")/$f.tmp" "$2/$(basename "$1")/$f"; done; }
restore() { [ -f "$1/checkpoint.bin" ] && return; finished "$2" || return 0; mkdir -p "$1"; cp "$2"/run.json "$2"/eval.csv "$2"/metrics.csv "$1"/ 2>/dev/null || true; }
step=${1:?usage: $0 pilot | arm VARIANT SEED... | report}
shift
case $step in
  pilot)
    "$BIN" compare "$E/r1_pilot_baseline.toml" --jobs 1 --out runs/r1_pilot_baseline \
      --results results/r1_pilot_baseline --figures docs/figures ;;
  arm)
    variant=${1:?a variant}; shift
    # The resolved variant specs (`<variant>.toml`), written as `compare` writes them.
    for c in r1_moving_target r1_old_policy r1_head_penalty; do
      "$BIN" compare "$E/$c.toml" --report-only --out "$OUT" > /dev/null
    done
    [ -f "$OUT/$variant.toml" ] || { echo "no variant $variant in R1's specs" >&2; exit 2; }
    for seed in "$@"; do
      dir=$OUT/$variant-seed$seed
      kept=$(kept_dir "$variant")
      finished "$dir" || restore "$dir" "$kept/$(basename "$dir")"
      finished "$dir" && continue
      resume=; [ -f "$dir/checkpoint.bin" ] && resume=--resume
      echo "=== $dir $(date -u +%FT%TZ)"
      "$BIN" train "$OUT/$variant.toml" --seed "$seed" --out "$dir" $resume > "$dir.log" 2>&1
      keep "$dir" "$kept"
    done ;;
  report)
    for kept in results/r1_moving_target results/r1_old_policy results/r1_head_penalty; do
      for run in "$kept"/*-seed*/; do [ -d "$run" ] && restore "$OUT/$(basename "$run")" "${run%/}"; done
    done
    "$BIN" compare "$E/r1_old_policy.toml" --report-only --out "$OUT" \
      --results results/r1_old_policy --figures docs/figures
    "$BIN" compare "$E/r1_moving_target.toml" --report-only --out "$OUT" \
      --results results/r1_moving_target --figures docs/figures
    "$BIN" compare "$E/r1_head_penalty.toml" --report-only --out "$OUT" \
      --results results/r1_head_penalty --figures docs/figures ;;
  *) echo "unknown step $step" >&2; exit 2 ;;
esac
