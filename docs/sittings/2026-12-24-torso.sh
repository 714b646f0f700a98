set -x
cd /work/main
B=$(ls -t target/release/deps/image_encoder-* | grep -v '\.d$' | head -1)
V=$(ls -t target/release/deps/vtrace_update-* | grep -v '\.d$' | head -1)
L=$(ls -t target/release/deps/learner-* | grep -v '\.d$' | head -1)
date -u
taskset -c 0 target/anchors-venv/bin/python benches/anchors/vision_anchor.py --resnet-only 2>&1 | grep frames
OPENBLAS_NUM_THREADS=1 taskset -c 0 target/card-venv/bin/python benches/anchors/conv_gemm_floor.py 32 64 2>&1 | tail -4
RAYON_NUM_THREADS=1 taskset -c 0 $B --bench 2>&1 | grep -v "^Benchmarking\|^$\|Warning\|outlier\|mild\|severe\|change:\|Performance\|No change\|p = "
taskset -c 0 target/anchors-venv/bin/python benches/anchors/vision_anchor.py --resnet-only 2>&1 | grep frames
for a in 648 9; do taskset -c 0 target/anchors-venv/bin/python benches/anchors/vtrace_anchor.py --actions $a 2>&1 | grep updates; done
RAYON_NUM_THREADS=1 taskset -c 0 $V --bench 2>&1 | grep "time:\|^vtrace_update_"
for a in 648 9; do taskset -c 0 target/anchors-venv/bin/python benches/anchors/vtrace_anchor.py --actions $a 2>&1 | grep updates; done
LEARNER_SIZES=vision RAYON_NUM_THREADS=1 taskset -c 0 $L --bench update_vision 2>&1 | grep "learner\[\|time:"
date -u
