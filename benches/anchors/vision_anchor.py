"""Python-stack anchors for the vision work (issue 27), our own script, one process, one core.

1. dm_control's Ant in the walls corridor (WallsCorridor + RunThroughCorridor) and in a random
   maze with targets (RandomMazeWithTargets + ManyGoalsMaze), with the egocentric camera at
   32 x 32 and 64 x 64 rendered by MuJoCo through OSMesa (MUJOCO_GL=osmesa): env steps/s with
   random actions, resets excluded (a maze reset rebuilds the model) and reported apart.
2. The IMPALA ResNet (16, 32, 32; two blocks per stage; 256 features; SAME padding) in JAX: one
   forward + backward (mean of the features as the loss) on a batch of frames, frames/s.

Usage: MUJOCO_GL=osmesa taskset -c 0 python benches/anchors/vision_anchor.py [--resnet-only] [--json out.json]
"""
import json
import os
import sys
import time

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import numpy as np


def env_rate(make, steps, label):
    env = make()
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    ts = env.reset()
    reset_s = time.perf_counter() - t
    n, t0 = 0, time.perf_counter()
    reset_total = 0.0
    while n < steps:
        a = rng.uniform(spec.minimum, spec.maximum, spec.shape)
        ts = env.step(a)
        n += 1
        if ts.last():
            r0 = time.perf_counter()
            env.reset()
            reset_total += time.perf_counter() - r0
    total = time.perf_counter() - t0 - reset_total
    shape = [v.shape for k, v in ts.observation.items() if "egocentric_camera" in k]
    return {"task": label, "steps_per_second": n / total, "first_reset_s": reset_s, "camera": str(shape)}


def dm_envs(size):
    from dm_control import composer
    from dm_control.locomotion.arenas import corridors, mazes
    from dm_control.locomotion.props import target_sphere
    from dm_control.locomotion.tasks import corridors as corridor_tasks
    from dm_control.locomotion.tasks import random_goal_maze
    from dm_control.locomotion.walkers import ant

    def corridor():
        walker = ant.Ant()
        walker.observables.egocentric_camera.width = size
        walker.observables.egocentric_camera.height = size
        arena = corridors.WallsCorridor(wall_gap=4.0, wall_width=2.0, wall_height=2.0, corridor_width=4.0, corridor_length=40.0)
        task = corridor_tasks.RunThroughCorridor(walker=walker, arena=arena, walker_spawn_position=(0.5, 0, 0), physics_timestep=0.005, control_timestep=0.05)
        return composer.Environment(task=task, time_limit=45, random_state=np.random.RandomState(0), strip_singleton_obs_buffer_dim=True)

    def maze():
        walker = ant.Ant()
        arena = mazes.RandomMazeWithTargets(x_cells=11, y_cells=11, xy_scale=2.0, max_rooms=4, room_min_size=3, room_max_size=5, spawns_per_room=1, targets_per_room=2)
        task = random_goal_maze.ManyGoalsMaze(walker=walker, maze_arena=arena, target_builder=target_sphere.TargetSphere, physics_timestep=0.005, control_timestep=0.05)
        walker.observables.egocentric_camera.width = size
        walker.observables.egocentric_camera.height = size
        return composer.Environment(task=task, time_limit=90, random_state=np.random.RandomState(0), strip_singleton_obs_buffer_dim=True)

    return corridor, maze


def resnet_rate(batch, side, reps):
    import jax
    import jax.numpy as jnp

    def conv(x, w, b):
        return jax.lax.conv_general_dilated(x, w, (1, 1), "SAME", dimension_numbers=("NHWC", "HWIO", "NHWC")) + b

    def pool(x):
        return jax.lax.reduce_window(x, -jnp.inf, jax.lax.max, (1, 3, 3, 1), (1, 2, 2, 1), "SAME")

    def init(key):
        params, cin = [], 3
        for c in (16, 32, 32):
            key, *ks = jax.random.split(key, 6)
            stage = {"conv": (jax.random.normal(ks[0], (3, 3, cin, c)) * 0.1, jnp.zeros(c)), "blocks": []}
            for b in range(2):
                stage["blocks"].append(((jax.random.normal(ks[1 + 2 * b], (3, 3, c, c)) * 0.1, jnp.zeros(c)), (jax.random.normal(ks[2 + 2 * b], (3, 3, c, c)) * 0.1, jnp.zeros(c))))
            params.append(stage)
            cin = c
        flat = 32 * (-(-side // 8)) ** 2
        key, k = jax.random.split(key)
        return params, (jax.random.normal(k, (flat, 256)) * 0.01, jnp.zeros(256))

    def forward(p, frames):
        stages, (lw, lb) = p
        x = frames / 255.0
        for st in stages:
            x = pool(conv(x, *st["conv"]))
            for (c0, c1) in st["blocks"]:
                x = x + conv(jax.nn.relu(conv(jax.nn.relu(x), *c0)), *c1)
        x = jax.nn.relu(x).reshape(x.shape[0], -1)
        return jax.nn.relu(x @ lw + lb)

    loss = lambda p, f: forward(p, f).mean()
    step = jax.jit(jax.value_and_grad(loss))
    params = init(jax.random.PRNGKey(0))
    frames = jax.random.randint(jax.random.PRNGKey(1), (batch, side, side, 3), 0, 256).astype(jnp.float32)
    jax.block_until_ready(step(params, frames))
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        jax.block_until_ready(step(params, frames))
        times.append(time.perf_counter() - t)
    med = float(np.median(times))
    return {"batch": batch, "side": side, "seconds": med, "frames_per_second": batch / med}


def main():
    out = {"env": [], "resnet": []}
    try:
        if "--resnet-only" in sys.argv:
            raise RuntimeError("skipped (--resnet-only)")
        for size in (32, 64):
            corridor, maze = dm_envs(size)
            out["env"].append(env_rate(corridor, 400, f"walls_corridor ant {size}x{size}"))
            out["env"].append(env_rate(maze, 400, f"maze ant {size}x{size}"))
            print(out["env"][-2], out["env"][-1], flush=True)
    except Exception as e:  # a machine without OSMesa: say so
        out["env_error"] = f"{type(e).__name__}: {e}"
        print(out["env_error"], flush=True)
    for batch, side in ((176, 32), (176, 64)):
        out["resnet"].append(resnet_rate(batch, side, 5))
        print(out["resnet"][-1], flush=True)
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
