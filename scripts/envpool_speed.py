"""EnvPool's Acrobot-v1 steps per second, random actions, one thread.

A peer of `launcher bench`'s environment rows (docs/performance.md): EnvPool
is C++ environments batched behind a Python call, so its rate with one env is
mostly the call's cost and with many envs the environments' own. Each env
count runs for SECONDS; the figure is env steps (over all envs) per second of
wall time and per CPU second.

Optional and never run in CI: it needs EnvPool (`target/sb3/bin/pip install
envpool`, into the venv of scripts/sb3_peers.py).

Usage: target/sb3/bin/python scripts/envpool_speed.py [--envs 1,64] [--seconds 3]
"""

import argparse
import time

import envpool
import numpy as np


def rate(num_envs, seconds):
    env = envpool.make("Acrobot-v1", env_type="gymnasium", num_envs=num_envs, num_threads=1, seed=1)
    env.reset()
    actions = np.random.default_rng(1).integers(0, 3, size=(1024, num_envs), dtype=np.int32)
    steps, i = 0, 0
    start, start_cpu = time.perf_counter(), time.process_time()
    while True:
        for _ in range(256):
            env.step(actions[i % 1024])  # EnvPool resets a finished env on its next step
            i += 1
        steps += 256 * num_envs
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            break
    cpu = time.process_time() - start_cpu
    env.close()
    return steps / elapsed, steps / max(cpu, 1e-9)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", default="1,64", help="comma list of env counts (default 1,64)")
    p.add_argument("--seconds", type=float, default=3.0, help="seconds per env count (default 3)")
    a = p.parse_args()
    try:
        counts = [int(n) for n in a.envs.split(",")]
    except ValueError:
        p.error(f"--envs wants a comma list of positive integers, got {a.envs!r}")
    if any(n <= 0 for n in counts):
        p.error(f"--envs wants positive env counts, got {a.envs!r}")
    if not a.seconds > 0:
        p.error(f"--seconds must be positive, got {a.seconds}")
    print(f"EnvPool {envpool.__version__} Acrobot-v1, random actions, num_threads=1")
    for n in counts:
        wall, cpu = rate(n, a.seconds)
        print(f"{n:>4} envs: {wall / 1e3:8.1f} k steps/s ({cpu / 1e3:.1f} k per CPU second)")


if __name__ == "__main__":
    main()
