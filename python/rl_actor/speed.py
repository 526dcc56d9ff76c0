"""Gymnasium's own stepping speed: the baseline ``launcher bench`` sets a
Python actor's transitions per second against.

``python -m rl_actor gym-speed ENV... [--seconds S]`` (hidden; for the
bench) makes each env with ``gymnasium.make`` (through :func:`envs.make`, so
the names and checks are a run's), one env, and steps it with
``env.action_space.sample()`` actions, resetting when an episode ends, for
``S`` seconds; it prints one JSON line per env: ``{"env": ..., "gym_id":
..., "gymnasium": "1.4.0", "steps": N, "seconds": s, "steps_per_s": r,
"cpu_s": c, "steps_per_cpu_s": q}`` (``cpu_s`` the process's CPU time
meanwhile: on a busy machine steps per CPU second vary less than per
second).
That is the plain Gymnasium loop with nothing of this package in it: the
ceiling a Python actor that steps the same env cannot pass by much.
"""

from __future__ import annotations

import time

from . import envs as envs_mod

#: Steps between looks at the clock.
CHUNK = 1000


def gym_speed(name: str, seconds: float) -> dict:
    """Steps per second of one ``gymnasium.make`` env of ``name`` with random actions, over ``seconds``."""
    import gymnasium

    env, _, _ = envs_mod.make(name)
    try:
        env.reset(seed=1)
        env.action_space.seed(1)
        step, sample, reset = env.step, env.action_space.sample, env.reset
        steps, start, cpu0 = 0, time.perf_counter(), time.process_time()
        while True:
            for _ in range(CHUNK):
                _, _, terminated, truncated, _ = step(sample())
                if terminated or truncated:
                    reset()
            steps += CHUNK
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
        cpu = time.process_time() - cpu0
    finally:
        env.close()
    return {
        "env": name,
        "gym_id": envs_mod.gym_id(name),
        "gymnasium": gymnasium.__version__,
        "steps": steps,
        "seconds": elapsed,
        "steps_per_s": steps / elapsed,
        "cpu_s": cpu,
        "steps_per_cpu_s": steps / cpu if cpu > 0 else None,
    }
