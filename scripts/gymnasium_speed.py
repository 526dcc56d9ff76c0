"""Gymnasium's Acrobot-v1 steps per second, one env, random actions.

The Python baseline that `launcher bench` prints beside its own environment
row, measured in the same run. Optional: it needs `pip install gymnasium`;
without it the bench says so and goes on.

Usage: python3 scripts/gymnasium_speed.py [SECONDS]   (prints steps/s)
"""

import sys
import time

import gymnasium as gym


def main() -> None:
    budget = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    env = gym.make("Acrobot-v1")
    env.reset(seed=1)
    env.action_space.seed(1)
    steps, start = 0, time.perf_counter()
    while True:
        for _ in range(1000):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            steps += 1
            if terminated or truncated:
                env.reset()
        elapsed = time.perf_counter() - start
        if elapsed >= budget:
            break
    print(f"{steps / elapsed:.1f} {gym.__version__}")


if __name__ == "__main__":
    main()
