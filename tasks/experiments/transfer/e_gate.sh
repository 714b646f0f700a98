#!/usr/bin/env bash
# Stage E's gate (issue 36), stated in e_box_teacher.toml's header before the first run: may
# quadruped-mb-proprio@2 / quadruped-mb-box@2 be published?
#   1. the teacher's policy, mean actions, puts the box on the target in >= 30 % of 30 episodes
#      (seed 3000) of its task;
#   2. acting alone, mean actions, 100 episodes (seed 5000) of the same task: the box-reading
#      default reduces the box-to-target distance more than the blind one, and the blind one more
#      than quadruped-gtt-proprio@2 alone — each paired difference of mean reductions (the same
#      episode list) with its 95 % bootstrap interval above 0.
# Prints the measurements as JSON lines and the verdict; exits 0 only when both hold.
#   tasks/experiments/transfer/e_gate.sh TEACHER_RUN MB_PROPRIO_RUN MB_BOX_RUN
set -euo pipefail
cd "$(dirname "$0")/../../.."
BIN=${INFOASYM:-target/release/infoasym}
[ $# -eq 3 ] || { echo "usage: $0 TEACHER_RUN MB_PROPRIO_RUN MB_BOX_RUN" >&2; exit 2; }
teacher=$1 proprio=$2 box=$3
# The quadruped's by default; the ball's gate sets TASK and BLIND (its walking default).
task=${TASK:-tasks/quadruped/move_box_to_one_target_progress.toml}
blind=${BLIND:-quadruped-gtt-proprio@2.0.0}
staging=$(mktemp -d)
trap 'rm -rf "$staging"' EXIT
policy=$("$BIN" eval "$teacher" --episodes 30 --seed 3000)
"$BIN" zoo publish "$proprio" --name gate-mb-proprio --version 0.0.1 --to "$staging" --eval-episodes 5 > /dev/null
"$BIN" zoo publish "$box" --name gate-mb-box --version 0.0.1 --to "$staging" --eval-episodes 5 > /dev/null
alone() { "$BIN" zoo behaviour "$1" --episodes 100 --seed 5000 --task "$task" --registry "$2"; }
out_box=$(alone gate-mb-box@0.0.1 "$staging")
out_proprio=$(alone gate-mb-proprio@0.0.1 "$staging")
out_gtt=$(alone "$blind" zoo)
python3 - "$policy" "$out_box" "$out_proprio" "$out_gtt" <<'PY'
import json, random, sys
policy = json.loads(sys.argv[1])
rows = [[json.loads(l) for l in a.splitlines() if l.strip()] for a in sys.argv[2:]]
(box, random_row), (proprio, _), (gtt, _) = rows
print(json.dumps({"teacher_policy": {k: policy[k] for k in ("episodes", "success_rate", "mean_return", "mean_box_displacement")}}))
for name, r in [("mb-box alone", box), ("mb-proprio alone", proprio), ("gtt-proprio@2 alone", gtt), ("random", random_row)]:
    print(json.dumps({"policy": name, **{k: r.get(k) for k in ("success_rate", "success_rate_95", "box_touched_rate", "mean_box_displacement", "mean_box_target_reduction", "box_target_reduction_95")}}))
def paired(a, b, seed):
    d = [x - y for x, y in zip(a, b)]
    rng = random.Random(seed)
    reps = sorted(sum(rng.choice(d) for _ in d) / len(d) for _ in range(20000))
    return sum(d) / len(d), reps[int(0.025 * len(reps))], reps[int(0.975 * len(reps)) - 1]
checks = [("policy: box on target >= 30 % of 30", policy["success_rate"] >= 0.30, f"{policy['success_rate']:.3f}")]
for label, a, b, seed in [("mb-box - mb-proprio", box, proprio, 1), ("mb-proprio - gtt-proprio@2", proprio, gtt, 2)]:
    m, lo, hi = paired(a["box_target_reductions"], b["box_target_reductions"], seed)
    checks.append((f"alone: reduction {label} > 0 (95 % interval)", lo > 0, f"{m:+.3f} m [{lo:+.3f}, {hi:+.3f}]"))
for name, ok, value in checks:
    print(f"  {'pass' if ok else 'FAIL'}  {name}: {value}")
verdict = all(ok for _, ok, _ in checks)
print("  => PASS" if verdict else "  => FAIL")
sys.exit(0 if verdict else 1)
PY
