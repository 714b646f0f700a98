"""The GEMM floor of the image encoder's convolutions (issue 40): each 3x3 convolution of the
paper's ResNet (16, 32, 32; two residual blocks per stage) written as its im2col matmuls, timed
with numpy (OpenBLAS) on one core, for a batch of 176 frames -- the shapes behind
`benches/image_encoder.rs`'s FLOP count:
  forward        [N*H*W, 9*cin] x [9*cin, cout]
  weight grad    [9*cin, N*H*W] x [N*H*W, cout]
  input grad     [N*H*W, cout]  x [cout, 9*cin]   (all but the first convolution)
Their sum bounds the convolutions' time in any im2col implementation on this core (im2col,
col2im, pools and the rest come on top).

    OPENBLAS_NUM_THREADS=1 taskset -c 0 target/card-venv/bin/python benches/anchors/conv_gemm_floor.py 32 64
"""
import sys, time
import numpy as np

N = 176
CHANNELS, BLOCKS = (16, 32, 32), 2


def shapes(side):
    out, cin = [], 3
    for s, c in enumerate(CHANNELS):
        out.append((f"stage{s}.conv", cin, c, side, 1, s > 0))
        side = (side + 1) // 2
        out.append((f"stage{s}.blocks", c, c, side, 2 * BLOCKS, True))
        cin = c
    return out


def best(m, k, n, reps=5):
    a = np.random.rand(m, k).astype(np.float32)
    b = np.random.rand(k, n).astype(np.float32)
    a @ b
    t = []
    for _ in range(reps):
        t0 = time.perf_counter()
        a @ b
        t.append(time.perf_counter() - t0)
    return min(t)


for side in map(int, sys.argv[1:] or ["32", "64"]):
    total_s = total_f = 0.0
    print(f"conv gemm floor [{side}x{side}, batch {N}] (OpenBLAS, 1 core):")
    for name, cin, cout, hw, count, input_grad in shapes(side):
        m, k = N * hw * hw, 9 * cin
        work = [(m, k, cout), (k, m, cout)] + ([(m, cout, k)] if input_grad else [])
        secs = sum(best(*w) for w in work)
        flop = sum(2 * a * b * c for a, b, c in work)
        total_s += secs * count
        total_f += flop * count
        print(f"  {name:<14} {cin:>2} -> {cout:<2} on {hw:>2}x{hw:<2} (x{count}): {secs*1e3:.2f} ms per batch each, "
              f"{flop/secs/1e9:.1f} GFLOP/s")
    print(f"  convolutions' matmuls alone: {total_s*1e3:.1f} ms per batch ({total_f/N/1e6:.2f} MFLOP/frame, "
          f"{total_f/total_s/1e9:.1f} GFLOP/s) -> at most {N/total_s:.0f} frames/s")
