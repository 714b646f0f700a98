"""The GEMM floor of one learner update: every matmul `Learner::update` performs (the shapes
behind `benches/learner.rs`'s FLOP count: forward passes, and for trained networks their input and
weight gradients), timed one by one with numpy (OpenBLAS) on one core. Their sum bounds the
updates/s of any implementation of this update on this core.

    OPENBLAS_NUM_THREADS=1 taskset -c 0 target/anchors-venv/bin/python benches/gemm_floor.py small medium paper

With GEMM_PER_SHAPE=1 it also prints every distinct shape alone, in the format the learner bench
prints burn's gemm with the same variable.
"""
import numpy as np, os, time, sys
from collections import Counter
K, ACT, TASK = 10, 8, 3
TES = {"small": 16, "medium": 16, "paper": 50}
SIZES = {"small": (32, 41, (64, 64), (128, 128), (64, 64)), "medium": (32, 41, (256, 256), (256, 256), (256, 256)),
         "paper": (512, 153, (300, 200), (400, 300), (300, 200))}
def t(m, k, n, reps):
    a = np.random.rand(m, k).astype(np.float32); b = np.random.rand(k, n).astype(np.float32)
    a @ b; best = 1e9
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(reps): a @ b
        best = min(best, (time.perf_counter() - t0) / reps)
    return best
for name in sys.argv[1:]:
    B, p, actor, critic, default = SIZES[name]
    TE = TES[name]
    nk, na = B * K, B * (K + 1)
    def layers(n, dims, enc=True):
        out = [(n, dims[i], dims[i + 1]) for i in range(len(dims) - 1)]
        if enc: out.append((n, TASK, TE))
        return out
    pol = lambda n: layers(n, [p + TE, actor[0], actor[1], 2 * ACT])
    cri = lambda n: layers(n, [p + TE + ACT, critic[0], critic[1], 1])
    pri = lambda n: layers(n, [p, default[0], default[1], 2 * ACT], enc=False)
    def fwd(ls): return [(m, k, n) for m, k, n in ls]
    def bwd(ls, weights=True):  # input grads [m,n]x[n,k]; weight grads [k,m]x[m,n]
        out = [(m, n, k) for m, k, n in ls]
        if weights: out += [(k, m, n) for m, k, n in ls]
        return out
    samples = 1
    work = fwd(pol(na)) * 2 + fwd(pri(na)) + fwd(cri(nk)) * (samples + 1)
    work += fwd(cri(nk)) + bwd(cri(nk))                      # critic step
    work += fwd(pol(nk)) + bwd(pol(nk)) + fwd(cri(nk)) + bwd(cri(nk), weights=False)  # actor step
    work += fwd(pri(nk)) + bwd(pri(nk))                      # default step
    reps = 200 if name != "paper" else 5
    if os.environ.get("GEMM_PER_SHAPE") == "1":
        for (m, k, n), count in sorted(Counter(work).items()):
            r = int(min(2000, max(3, 2e8 / (2 * m * k * n))))
            best = t(m, k, n, r)
            print(f"gemm shape [{name}] {m}x{k}x{n} (x{count}): {best*1e6:.1f} us, {2*m*k*n/best/1e9:.1f} GFLOP/s (OpenBLAS)")
    secs = sum(t(m, k, n, reps) for m, k, n in work)
    flop = sum(2 * m * k * n for m, k, n in work) / 1e9
    print(f"gemm floor [{name}]: {len(work)} matmuls, {flop:.3f} GFLOP, {secs*1e3:.2f} ms/update (OpenBLAS, 1 core) "
          f"-> at most {1/secs:.0f} updates/s, {flop/secs:.1f} GFLOP/s")
