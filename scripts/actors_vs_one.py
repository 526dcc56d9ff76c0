"""Env steps to the goal with actors against one process, over many seeds, with the uncertainty of the ratio.

For each seed, `launcher --actors 0 ARGS --seed S` (one process, deterministic) and, per `--mode`,
`launcher MODE ARGS --seed S`, each stopping at a 100-episode mean of --goal; then, per mode, the median env
steps to the goal over the seeds divided by one process's median, that ratio on each block of ten seeds, and a
95 % interval from a paired bootstrap over the seeds (2000 resamples of the seed set, both sides resampled
together). A seed that misses the goal counts as slower than any that reached it.

The point of the interval: one process is one draw per seed, so a ratio over ten seeds moves by ±10-20 % between
modes that run the same algorithm (measured with `--actors 1 --envs 1 --lockstep 1`, which plays exactly one
process's loop with other random streams: 0.78-1.01 over four blocks of ten seeds). A goal such as "within 1.05x"
needs the interval, not one block.

Usage (from the repository root, after `cargo build --release`):
    python3 scripts/actors_vs_one.py --seeds 221-260 --mode "--actors 2" --mode "--actors 1 --envs 1 --lockstep 1" \
        -- --algo dqn --preset tuned --episodes 1500
Each mode may be given more than once (asynchronous runs differ); --runs N repeats every mode N times; --out FILE
keeps every run's env steps and seconds per seed (a JSON line per run) for pooling runs later, and --one FILE takes
one process's runs from such a file instead of running them again.
"""

import argparse
import json
import math
import os
import random
import shlex
import statistics
import subprocess
import tempfile

from seedlist import seeds_of

LAUNCHER = os.path.join(os.path.dirname(__file__), "..", "target", "release", "launcher")


def steps_to_goal(launcher, mode, args, seed, goal):
    """Env steps and the learner's wall seconds when the run's 100-episode mean first reached `goal`, or
    (None, None)."""
    with tempfile.TemporaryDirectory() as d:
        metrics = os.path.join(d, "m.jsonl")
        cmd = [launcher, *mode, *args, "--seed", str(seed), "--until-mean100", f"{goal:g}", "--metrics", metrics, "-q"]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=1800)
        with open(metrics) as f:
            summary = json.loads(f.read().splitlines()[-1])["summary"]
        reached = summary["mean100_reached"].get(f"{goal:g}")
        return (reached["env_steps"], reached["wall_s"]) if reached else (None, None)


def earlier_one_process(path, seeds, args, goal):
    """One process's env steps per seed from the `--actors 0` line of an earlier `--out` file, run with the same
    flags and goal."""
    with open(path) as f:
        runs = [json.loads(line) for line in f if line.strip()]
    line = next((r for r in runs if r["mode"] == "--actors 0"), None)
    if line is None:
        raise SystemExit(f"{path}: no one-process line (mode --actors 0)")
    if (line.get("args"), line.get("goal")) != (args, goal):
        raise SystemExit(f"{path}: one process ran {line.get('args')} to {line.get('goal')}, not {args} to {goal}")
    one, seconds = line["steps"], line.get("seconds", {})
    missing = [s for s in seeds if str(s) not in one]
    if missing:
        raise SystemExit(f"{path}: no one-process run of seeds {missing[:5]}{'...' if len(missing) > 5 else ''}")
    return {s: one[str(s)] for s in seeds}, {s: seconds.get(str(s)) for s in seeds}


def runs_of(launcher, mode, args, seeds, goal):
    """Env steps and seconds to the goal per seed, of one run of every seed in `mode`."""
    runs = {s: steps_to_goal(launcher, mode, args, s, goal) for s in seeds}
    return {s: r[0] for s, r in runs.items()}, {s: r[1] for s, r in runs.items()}


def seconds_of(seconds, seeds):
    """The median wall seconds to the goal as a clause for the report line (a seed that missed counts as slowest);
    empty where no time was kept (an earlier --out file without them)."""
    if all(seconds.get(s) is None for s in seeds):
        return ""
    median = statistics.median(seconds[s] if seconds[s] is not None else math.inf for s in seeds)
    return f"; median {median:.2f} s to the goal" if math.isfinite(median) else "; fewer than half reached the goal"


def ratio(a, b):
    """a / b for medians that may be infinite (fewer than half the seeds reached the goal): inf when only a is,
    0 when only b is, NaN when both are."""
    if math.isfinite(a) and math.isfinite(b):
        return a / b
    if math.isfinite(b):
        return math.inf
    return 0.0 if math.isfinite(a) else math.nan


def shown(x, fmt):
    """x formatted, or a dash where it is not a number (a median of seeds fewer than half of which reached)."""
    return format(x, fmt) if math.isfinite(x) else "—"


def median_steps(steps, seeds):
    return statistics.median(steps[s] if steps[s] is not None else math.inf for s in seeds)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=seeds_of, default=seeds_of("221-260"), help="e.g. 221-260 (default), 1,2,3 or 1-3,7")
    p.add_argument("--mode", action="append", required=True, help='launcher flags of a mode, e.g. "--actors 2"')
    p.add_argument("--runs", type=int, default=1, help="runs of every mode (default 1)")
    p.add_argument("--goal", type=float, default=-100.0, help="the 100-episode mean to reach (default -100)")
    p.add_argument("--launcher", default=LAUNCHER)
    p.add_argument("--one", metavar="FILE", help="take one process's env steps from an earlier --out FILE instead of "
                   "running it again (it is deterministic; every seed must be there)")
    p.add_argument("--out", metavar="FILE", help="also write every run's env steps per seed, a JSON line per run")
    p.add_argument("args", nargs="*", help="flags for every run (after --), e.g. --algo dqn --preset tuned")
    a = p.parse_args()
    if a.one:
        one, one_s = earlier_one_process(a.one, a.seeds, a.args, a.goal)
    else:
        one, one_s = runs_of(a.launcher, ["--actors", "0"], a.args, a.seeds, a.goal)
    if a.out:
        with open(a.out, "w") as out:
            report(a, one, one_s, out)
    else:
        report(a, one, one_s, None)


def report(a, one, one_s, out):
    """Runs every mode and prints its ratio to one process's env steps (`one`), writing every run to `out` (an
    open file, or None)."""
    m1 = median_steps(one, a.seeds)
    if out:
        print(json.dumps({"mode": "--actors 0", "run": 1, "args": a.args, "goal": a.goal, "steps": one,
                          "seconds": one_s}), file=out, flush=True)
    median = f"median {m1 / 1000:.1f} k" if math.isfinite(m1) else "no median (fewer than half reached)"
    print(f"one process: {sum(v is not None for v in one.values())}/{len(a.seeds)} seeds, {median}"
          f"{seconds_of(one_s, a.seeds)}")
    rng = random.Random(0)
    resamples = [[rng.choice(a.seeds) for _ in a.seeds] for _ in range(2000)]
    blocks = [a.seeds[i : i + 10] for i in range(0, len(a.seeds), 10)]
    for mode in a.mode:
        for run in range(a.runs):
            steps, secs = runs_of(a.launcher, shlex.split(mode), a.args, a.seeds, a.goal)
            if out:
                print(json.dumps({"mode": mode, "run": run + 1, "steps": steps, "seconds": secs}), file=out, flush=True)
            ratios = sorted(x for x in (ratio(median_steps(steps, r), median_steps(one, r)) for r in resamples)
                            if not math.isnan(x))
            point = ratio(median_steps(steps, a.seeds), m1)
            finite = ratios and math.isfinite(point) and point > 0
            lo, hi = (ratios[len(ratios) * 25 // 1000], ratios[len(ratios) * 975 // 1000 - 1]) if finite else (math.nan,) * 2
            print(
                f"{mode} (run {run + 1}): {sum(v is not None for v in steps.values())}/{len(a.seeds)} seeds, "
                f"ratio {shown(point, '.3f')} "
                f"({f'95 % interval {lo:.2f}-{hi:.2f}' if finite else 'no interval'}); per block of ten seeds "
                f"{', '.join(shown(ratio(median_steps(steps, b), median_steps(one, b)), '.2f') for b in blocks)}"
                f"{seconds_of(secs, a.seeds)}"
            )


if __name__ == "__main__":
    main()
