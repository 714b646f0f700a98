#!/usr/bin/env bash
# Stage E (issue 36), box pretraining and box transfer in the paper's room, resumable: rerun it
# after a kill or in a new session and every run picks up from its checkpoint (finished runs are
# kept). Steps, in order:
#   alone    the defaults alone in the paper's room (results/e_box/defaults-alone.jsonl)
#   pilots   the baseline pilot (entropy targets) and frozen GTT@2's target-KL pilot
#   teacher  the box teacher (e_box_teacher.toml) and the paper's-way pilot (learned MB-box)
#   gate     distil MB-proprio / MB-box from the teacher, then e_gate.sh
#   ball     the jumping ball's teacher, distilled defaults and gate (item 7)
#   transfer the box-transfer comparison (e_box_transfer.toml, written after the pilots)
#   tasks/experiments/transfer/e_run.sh [step ...]   (default: alone pilots teacher)
# BIN (default target/release/infoasym) names the binary; each training run is single-threaded.
set -euo pipefail
cd "$(dirname "$0")/../../.."
BIN=${BIN:-target/release/infoasym}
export RAYON_NUM_THREADS=1
steps=("$@")
[ ${#steps[@]} -gt 0 ] || steps=(alone pilots teacher)
E=tasks/experiments/transfer
for step in "${steps[@]}"; do
  echo "=== $step $(date -u +%FT%TZ)"
  case $step in
    alone)
      out=results/e_box/defaults-alone.jsonl
      mkdir -p results/e_box
      : > "$out"
      for task in tasks/quadruped/move_box_to_one_target_progress.toml tasks/quadruped/move_box_to_2_targets.toml; do
        for ref in quadruped-gtt-proprio@2.0.0 quadruped-mb-proprio@1.0.0 quadruped-mb-box@1.0.0; do
          for mode in "" --sampled; do
            "$BIN" zoo behaviour "$ref" --episodes 100 --seed 5000 --task "$task" $mode \
              | python3 -c "import json,sys; [print(json.dumps({**json.loads(l), 'reference': '$ref', 'box_target_reductions': None})) for l in sys.stdin]" >> "$out"
          done
        done
      done ;;
    pilots)
      for c in e_pilot_baseline e_pilot_kl_gtt; do
        "$BIN" compare "$E/$c.toml" --jobs 1 --out "runs/e/$c" --results "results/$c" --figures docs/figures
      done ;;
    teacher)
      for exp in e_box_teacher e_mb_box_alongside_pilot; do
        dir=runs/e/$exp
        if [ -f "$dir/checkpoint.bin" ]; then resume=--resume; else resume=; fi
        python3 -c "import json,sys; sys.exit(0 if json.load(open('$dir/run.json')).get('finished') else 1)" 2>/dev/null \
          || "$BIN" train "$E/$exp.toml" --out "$dir" $resume
        mkdir -p "results/e_box/$exp"
        cp "$dir"/eval.csv "$dir"/metrics.csv "$dir"/run.json "results/e_box/$exp/"
      done ;;
    gate)
      for info in proprio proprio,box; do
        name=mb-$(echo "$info" | tr , -)
        [ -f "runs/e/distilled-$name/run.json" ] || "$BIN" distil runs/e/e_box_teacher --info "$info" \
          --out "runs/e/distilled-$name" --episodes 100 --episode-seed 4000
        mkdir -p "results/e_box/distilled-$name"
        cp "runs/e/distilled-$name"/distil.csv "results/e_box/distilled-$name/"
      done
      "$E/e_gate.sh" runs/e/e_box_teacher runs/e/distilled-mb-proprio runs/e/distilled-mb-proprio-box \
        | tee results/e_box/gate.txt ;;
    ball)
      # Item 7 of issue 36: the jumping ball's teacher, then its distilled defaults and its gate.
      dir=runs/e/e_ball_box_teacher
      if [ -f "$dir/checkpoint.bin" ]; then resume=--resume; else resume=; fi
      python3 -c "import json,sys; sys.exit(0 if json.load(open('$dir/run.json')).get('finished') else 1)" 2>/dev/null \
        || "$BIN" train "$E/e_ball_box_teacher.toml" --out "$dir" $resume
      mkdir -p results/e_box/e_ball_box_teacher
      cp "$dir"/eval.csv "$dir"/metrics.csv "$dir"/run.json results/e_box/e_ball_box_teacher/
      for info in proprio proprio,box; do
        name=ball-mb-$(echo "$info" | tr , -)
        [ -f "runs/e/distilled-$name/run.json" ] || "$BIN" distil "$dir" --info "$info" \
          --out "runs/e/distilled-$name" --episodes 100 --episode-seed 4000
        mkdir -p "results/e_box/distilled-$name"
        cp "runs/e/distilled-$name"/distil.csv "results/e_box/distilled-$name/"
      done
      TASK=tasks/jumping_ball/move_box_to_one_target_progress.toml BLIND=ball-gtt-proprio@2.0.0 INFOASYM=$BIN \
        "$E/e_gate.sh" "$dir" runs/e/distilled-ball-mb-proprio runs/e/distilled-ball-mb-proprio-box \
        | tee results/e_box/gate-ball.txt ;;
    transfer)
      "$BIN" compare "$E/e_box_transfer.toml" --jobs 2 --out runs/e/e_box_transfer \
        --results results/e_box_transfer --figures docs/figures ;;
    *) echo "unknown step $step" >&2; exit 2 ;;
  esac
done
