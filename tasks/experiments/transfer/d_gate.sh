#!/usr/bin/env bash
# Stage D's gate (issue 23): may the MB-proprio@2 / MB-box@2 pretraining runs be published?
# For each run: its policy with mean actions over 30 episodes must put the box on the target in
# >= 30 % of them; its default, published to a staging zoo and acting alone with mean actions over
# 30 episodes of its source task, must touch the box (move it >= 0.1 m) in >= 50 % and move it
# >= 0.5 m on average. Prints the measurements as JSON lines and a verdict per run; exits 0 when
# every run passes.
#   tasks/experiments/transfer/d_gate.sh [run folder ...]   (default: runs/d_pretrain/mb-*)
set -euo pipefail
cd "$(dirname "$0")/../../.."
BIN=${INFOASYM:-target/release/infoasym}
runs=("$@")
[ ${#runs[@]} -gt 0 ] || runs=(runs/d_pretrain/mb-proprio runs/d_pretrain/mb-box)
staging=$(mktemp -d)
trap 'rm -rf "$staging"' EXIT
all=0
for run in "${runs[@]}"; do
  name=gate-$(basename "$run")
  policy=$("$BIN" eval "$run" --episodes 30 --seed 3000)
  "$BIN" zoo publish "$run" --name "$name" --version 0.0.1 --to "$staging" --eval-episodes 5 > /dev/null
  alone=$("$BIN" zoo behaviour "$name@0.0.1" --episodes 30 --seed 3000 --registry "$staging" | head -1)
  echo "$run policy: $(echo "$policy" | python3 -c 'import json,sys; r=json.load(sys.stdin); print(json.dumps({k: r[k] for k in ("episodes","success_rate","mean_return","mean_box_displacement","box_touched_rate")}))')"
  echo "$run default alone: $alone"
  verdict=$(python3 - "$policy" "$alone" <<'PY'
import json, sys
policy, alone = json.loads(sys.argv[1]), json.loads(sys.argv[2])
checks = [
    ("policy: box on target >= 30 %", policy["success_rate"] >= 0.30, policy["success_rate"]),
    ("default alone: touches the box >= 50 %", (alone["box_touched_rate"] or 0) >= 0.50, alone["box_touched_rate"]),
    ("default alone: moves it >= 0.5 m", (alone["mean_box_displacement"] or 0) >= 0.5, alone["mean_box_displacement"]),
]
for name, ok, value in checks:
    print(f"  {'pass' if ok else 'FAIL'}  {name}: {value:.3f}")
print("  => PASS" if all(ok for _, ok, _ in checks) else "  => FAIL")
PY
)
  echo "$verdict"
  echo "$verdict" | grep -q "=> PASS" || all=1
done
exit $all
