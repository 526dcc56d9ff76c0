"""Env steps until the 100-episode mean return first reaches a goal (-100), over seeds.

The sweep behind `--preset tuned` (docs/performance.md): each call trains one
setting in one process on several seeds and prints the env steps each seed
took (None: not within the episode budget), their median, and wall times.

Usage (from the repository root, after `cargo build --release`):
    python3 scripts/tune.py [--seeds 1,2,3,4,5] [--episodes 600] -- FLAGS...
e.g.
    python3 scripts/tune.py -- --algo td-a2c --hidden 64 --lr 1e-3
    python3 scripts/tune.py --goal 475 --seeds 1,2,3 --episodes 1000 -- --env cartpole-v1 --algo mc-a2c --preset tuned
"""

import argparse
import json
import os
import statistics
import subprocess
import tempfile

LAUNCHER = os.path.join(os.path.dirname(__file__), "..", "target", "release", "launcher")


def run(flags, seed, episodes, goal, out):
    subprocess.run(
        [LAUNCHER, "--actors", "0", *flags, "--seed", str(seed), "--episodes", str(episodes),
         "--until-mean100", goal, "--metrics", out, "-q"],
        check=True,
    )
    with open(out) as f:
        summary = json.loads(f.read().splitlines()[-1])["summary"]
    reached = summary["stopped"] == "until-mean100"
    return (summary["env_steps"] if reached else None), summary["wall_s"], summary.get("best_mean100")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1,2,3,4,5")
    p.add_argument("--episodes", type=int, default=600)
    p.add_argument("--goal", default="-100", help="the 100-episode mean to reach (CartPole: 475)")
    p.add_argument("flags", nargs=argparse.REMAINDER)
    a = p.parse_args()
    flags = [f for f in a.flags if f != "--"]
    seeds = [int(s) for s in a.seeds.split(",")]
    with tempfile.TemporaryDirectory() as d:
        res = [run(flags, s, a.episodes, a.goal, os.path.join(d, f"{s}.jsonl")) for s in seeds]
    steps = [r[0] for r in res]
    got = sum(s is not None for s in steps)
    # A seed that missed counts as larger than any that reached the goal.
    median = statistics.median(float("inf") if s is None else s for s in steps)
    median = None if median == float("inf") else median
    print(" ".join(flags), f"| reached {got}/{len(steps)} | steps {steps} | median {median}",
          f"| wall s {[round(r[1], 2) for r in res]} | best mean100 {[r[2] for r in res]}")


if __name__ == "__main__":
    main()
