"""JAX anchor for the V-trace learner update (issue 28), our own script, one process, one core.

The same update as `benches/vtrace_update.rs` at the experiment's sizes: B sequences of T + 1
steps of a 32 x 32 RGB frame, a one-hot previous action over A actions and the previous
reward; IMPALA's ResNet torso (channels 8, 16, 16; one residual block per stage; 128 features;
SAME padding) -> concat -> LSTM(128) with resets at episode starts (lax.scan) -> logits (A) and
value; a learned vector default (A logits); KL[pi || pi0] in the rewards and the policy loss;
V-trace targets and advantages from rlax (`vtrace_td_error_and_advantage`, vmapped over the
batch); baseline 0.5; distillation KL for the default; Adam (b1 0, b2 0.99) with per-tensor
gradient-norm clipping at 40 (optax). One jitted step, median seconds over repetitions.

Usage: taskset -c 0 python benches/anchors/vtrace_anchor.py [--actions 648] [--json out.json]
"""
import json
import os
import sys
import time

os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import numpy as np
import jax
import jax.numpy as jnp
import optax
import rlax

T, B, SIDE, H, FEAT = 20, 16, 32, 128, 128
CHANNELS = (8, 16, 16)


def conv(x, w, b):
    return jax.lax.conv_general_dilated(x, w, (1, 1), "SAME", dimension_numbers=("NHWC", "HWIO", "NHWC")) + b


def pool(x):
    return jax.lax.reduce_window(x, -jnp.inf, jax.lax.max, (1, 3, 3, 1), (1, 2, 2, 1), "SAME")


def dense(key, i, o):
    return (jax.random.normal(key, (i, o)) / np.sqrt(i), jnp.zeros(o))


def init(key, actions):
    params, cin = {"stages": []}, 3
    for c in CHANNELS:
        key, k0, k1, k2 = jax.random.split(key, 4)
        params["stages"].append({
            "conv": (jax.random.normal(k0, (3, 3, cin, c)) * 0.1, jnp.zeros(c)),
            "blocks": [((jax.random.normal(k1, (3, 3, c, c)) * 0.1, jnp.zeros(c)), (jax.random.normal(k2, (3, 3, c, c)) * 0.1, jnp.zeros(c)))],
        })
        cin = c
    side = SIDE
    for _ in CHANNELS:
        side = -(-side // 2)
    key, k1, k2, k3, k4, k5 = jax.random.split(key, 6)
    params["linear"] = dense(k1, CHANNELS[-1] * side * side, FEAT)
    d_in = FEAT + actions + 1
    params["lstm_x"] = dense(k2, d_in, 4 * H)
    params["lstm_h"] = dense(k3, H, 4 * H)
    params["policy"] = dense(k4, H, actions)
    params["value"] = dense(k5, H, 1)
    return params, {"logits": jnp.zeros(actions)}


def torso(p, frames):
    x = frames / 255.0
    for st in p["stages"]:
        x = pool(conv(x, *st["conv"]))
        for (c0, c1) in st["blocks"]:
            x = x + conv(jax.nn.relu(conv(jax.nn.relu(x), *c0)), *c1)
    x = jax.nn.relu(x).reshape(x.shape[0], -1)
    return jax.nn.relu(x @ p["linear"][0] + p["linear"][1])


def unroll(p, frames, prev_action, prev_reward, starts, state):
    n = frames.shape[0] * frames.shape[1]
    f = torso(p, frames.reshape((n,) + frames.shape[2:])).reshape(frames.shape[0], frames.shape[1], FEAT)
    x = jnp.concatenate([f, prev_action, prev_reward[..., None]], axis=-1)

    def step(carry, inp):
        c, h = carry
        xt, st = inp
        keep = (1.0 - st)[:, None]
        c, h = c * keep, h * keep
        g = xt @ p["lstm_x"][0] + p["lstm_x"][1] + h @ p["lstm_h"][0] + p["lstm_h"][1]
        i, fg, o, u = jnp.split(g, 4, axis=-1)
        c = jax.nn.sigmoid(fg) * c + jax.nn.sigmoid(i) * jnp.tanh(u)
        h = jax.nn.sigmoid(o) * jnp.tanh(c)
        return (c, h), h

    _, hs = jax.lax.scan(step, state, (x, starts))
    logits = hs @ p["policy"][0] + p["policy"][1]
    values = (hs @ p["value"][0] + p["value"][1])[..., 0]
    return logits, values


def make_update(actions, alpha=0.01, gamma=0.99):
    opt = optax.adam(3e-4, b1=0.0, b2=0.99, eps=1e-8)
    # Per-tensor norm clipping, as burn's GradientClippingConfig::Norm.
    def clip(g):
        return jax.tree_util.tree_map(lambda t: t * jnp.minimum(1.0, 40.0 / (jnp.linalg.norm(t) + 1e-12)), g)

    def loss(params, batch):
        agent, default = params
        logits, values = unroll(agent, batch["frames"], batch["prev_action"], batch["prev_reward"], batch["starts"], batch["state"])
        lp = jax.nn.log_softmax(logits[:-1])  # [T, B, A]
        lp0 = jax.nn.log_softmax(default["logits"])
        kl_agent = jnp.sum(jnp.exp(lp) * (lp - jax.lax.stop_gradient(lp0)), -1)
        kl_default = jnp.sum(jnp.exp(jax.lax.stop_gradient(lp)) * (jax.lax.stop_gradient(lp) - lp0), -1)
        taken = jnp.take_along_axis(lp, batch["actions"][..., None], -1)[..., 0]
        rhos = jnp.exp(jax.lax.stop_gradient(taken) - batch["behaviour"])
        r = jnp.clip(batch["rewards"], -1, 1) - alpha * jax.lax.stop_gradient(kl_agent)
        disc = gamma * (1.0 - batch["ends"])
        v = jax.lax.stop_gradient(values)
        # rlax takes one trajectory, time-major; vmap over the batch axis (1).
        out = jax.vmap(rlax.vtrace_td_error_and_advantage, in_axes=(1, 1, 1, 1, 1), out_axes=1)(v[:-1], v[1:], r, disc, rhos)
        pg = -jnp.mean(taken * out.pg_advantage)
        vs = jax.lax.stop_gradient(out.errors + v[:-1])
        baseline = 0.5 * 0.5 * jnp.mean((vs - values[:-1]) ** 2)
        return pg + baseline + alpha * jnp.mean(kl_agent) + jnp.mean(kl_default)

    @jax.jit
    def update(params, opt_state, batch):
        l, g = jax.value_and_grad(loss)(params, batch)
        updates, opt_state = opt.update(clip(g), opt_state, params)
        return optax.apply_updates(params, updates), opt_state, l

    return opt, update


def bench(actions, reps):
    key = jax.random.PRNGKey(0)
    params = init(key, actions)
    opt, update = make_update(actions)
    opt_state = opt.init(params)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, actions, (T + 1, B))
    batch = {
        "frames": jnp.asarray(rng.integers(0, 256, (T + 1, B, SIDE, SIDE, 3)).astype(np.float32)),
        "prev_action": jnp.asarray(np.eye(actions, dtype=np.float32)[acts]),
        "prev_reward": jnp.zeros((T + 1, B)),
        "starts": jnp.asarray((rng.random((T + 1, B)) < 0.01).astype(np.float32)),
        "state": (jnp.zeros((B, H)), jnp.zeros((B, H))),
        "actions": jnp.asarray(acts[:-1]),
        "behaviour": jnp.full((T, B), -np.log(actions), dtype=jnp.float32),
        "rewards": jnp.asarray((rng.random((T, B)) < 0.02).astype(np.float32)),
        "ends": jnp.zeros((T, B)),
    }
    params, opt_state, l = update(params, opt_state, batch)
    jax.block_until_ready(l)
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        params, opt_state, l = update(params, opt_state, batch)
        jax.block_until_ready(l)
        times.append(time.perf_counter() - t)
    med = float(np.median(times))
    return {"actions": actions, "T": T, "B": B, "side": SIDE, "seconds": med, "updates_per_second": 1.0 / med}


def main():
    acts = [int(sys.argv[sys.argv.index("--actions") + 1])] if "--actions" in sys.argv else [648, 9]
    out = [bench(a, 15) for a in acts]
    for o in out:
        print(o, flush=True)
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
