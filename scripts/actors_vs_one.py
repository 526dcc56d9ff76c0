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
one process's runs from such a file instead of running them again. With two modes or more, the first run of each
later mode is also set against the first mode's, seed by seed (the ratio of their medians with a paired interval,
and on how many seeds the later mode was faster): "--vtrace false" against "--actors 2", say. Each line also says
how many env steps were in unfinished episodes at the goal (counted by the goal, not yet by the mean: about half an
episode per environment beyond the first). --from FILE prints the report of an earlier --out file again, running
nothing:
    python3 scripts/actors_vs_one.py --from target/ppo.jsonl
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
    """Env steps, the learner's wall seconds and the env steps of unfinished episodes when the run's 100-episode
    mean first reached `goal`, or (None, None, None).

    Unfinished: the env steps consumed by then less the lengths of the episodes finished by then, the steps that
    the goal counts but whose returns the mean cannot yet (none with one environment; about half an episode per
    environment with many)."""
    with tempfile.TemporaryDirectory() as d:
        metrics = os.path.join(d, "m.jsonl")
        cmd = [launcher, *mode, *args, "--seed", str(seed), "--until-mean100", f"{goal:g}", "--metrics", metrics, "-q"]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=1800)
        with open(metrics) as f:
            lines = [json.loads(line) for line in f if line.strip()]
        reached = lines[-1]["summary"]["mean100_reached"].get(f"{goal:g}")
        if not reached:
            return None, None, None
        finished = sum(x["length"] for x in lines if "length" in x and x["episode"] <= reached["episode"])
        return reached["env_steps"], reached["wall_s"], reached["env_steps"] - finished


def earlier_one_process(path, seeds, args, goal):
    """One process's env steps and seconds per seed from an earlier `--out` file (`recorded`), run with the same
    flags and goal."""
    rec_args, rec_goal, _, (one, seconds, unfinished), _ = recorded(path)
    if (rec_args, rec_goal) != (args, goal):
        raise SystemExit(f"{path}: one process ran {rec_args} to {rec_goal}, not {args} to {goal}")
    missing = [s for s in seeds if s not in one]
    if missing:
        raise SystemExit(f"{path}: no one-process run of seeds {missing[:5]}{'...' if len(missing) > 5 else ''}")
    return tuple({s: d.get(s) for s in seeds} for d in (one, seconds, unfinished))


def runs_of(launcher, mode, args, seeds, goal):
    """Env steps, seconds and unfinished env steps at the goal per seed (`steps_to_goal`), of one run of every
    seed in `mode`."""
    runs = {s: steps_to_goal(launcher, mode, args, s, goal) for s in seeds}
    return tuple({s: r[i] for s, r in runs.items()} for i in range(3))


def unfinished_of(unfinished, steps, seeds):
    """The median env steps in unfinished episodes at the goal, and their median share of the env steps to it,
    as a clause for the report line; empty where none were kept (an earlier --out file without them) or fewer
    than half the seeds reached the goal."""
    kept = [s for s in seeds if (unfinished or {}).get(s) is not None and steps.get(s)]
    if len(kept) * 2 < len(seeds):
        return ""
    n = statistics.median(unfinished[s] for s in kept)
    share = statistics.median(unfinished[s] / steps[s] for s in kept)
    return f"; at the goal a median {n:.0f} env steps ({100 * share:.1f} %) in unfinished episodes"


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


def interval(point, ratios):
    """The 95 % interval of sorted bootstrap `ratios` as report text, where the point ratio is a number."""
    ratios = sorted(x for x in ratios if not math.isnan(x))
    if not (ratios and math.isfinite(point) and point > 0):
        return "no interval"
    return f"95 % interval {ratios[len(ratios) * 25 // 1000]:.2f}-{ratios[len(ratios) * 975 // 1000 - 1]:.2f}"


def recorded(path):
    """An earlier --out file as (the args, goal and seeds of its runs, one process's steps and seconds, and the
    other runs as (mode, steps, seconds) in their order), seeds as numbers."""
    per_seed = lambda d: {int(k): v for k, v in (d or {}).items()}
    try:
        with open(path) as f:
            lines = [json.loads(line) for line in f if line.strip()]
        if not lines:
            raise ValueError("it is empty")
        one = lines[0]
        if one.get("mode") != "--actors 0":
            raise ValueError("its first line is not one process's run")
        seeds = sorted(per_seed(one["steps"]))
        runs = [(r["mode"], per_seed(r["steps"]), per_seed(r.get("seconds")), per_seed(r.get("unfinished")))
                for r in lines[1:]]
    except (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError) as e:
        raise SystemExit(f"{path}: not an --out file of this script ({e})")
    for mode, steps, *_ in runs:
        if sorted(steps) != seeds:
            raise SystemExit(f"{path}: the run of {mode!r} has other seeds than one process's")
    one_process = (per_seed(one["steps"]), per_seed(one.get("seconds")), per_seed(one.get("unfinished")))
    return one["args"], one["goal"], seeds, one_process, runs


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=seeds_of, default=seeds_of("221-260"), help="e.g. 221-260 (default), 1,2,3 or 1-3,7")
    p.add_argument("--mode", action="append", help='launcher flags of a mode, e.g. "--actors 2" (one at least)')
    p.add_argument("--runs", type=int, default=1, help="runs of every mode (default 1)")
    p.add_argument("--goal", type=float, default=-100.0, help="the 100-episode mean to reach (default -100)")
    p.add_argument("--launcher", default=LAUNCHER)
    p.add_argument("--one", metavar="FILE", help="take one process's env steps from an earlier --out FILE instead of "
                   "running it again (it is deterministic; every seed must be there)")
    p.add_argument("--out", metavar="FILE", help="also write every run's env steps per seed, a JSON line per run")
    p.add_argument("--from", dest="recorded", metavar="FILE", help="report an earlier --out FILE again; runs nothing, "
                   "so it takes no other option")
    p.add_argument("args", nargs="*", help="flags for every run (after --), e.g. --algo dqn --preset tuned")
    a = p.parse_args()
    if a.recorded:
        given = [f for f, v in (("--seeds", a.seeds != p.get_default("seeds")), ("--mode", a.mode),
                                ("--runs", a.runs != 1), ("--goal", a.goal != -100.0), ("--launcher", a.launcher != LAUNCHER),
                                ("--one", a.one), ("--out", a.out), ("launcher flags", a.args)) if v]
        if given:
            p.error(f"--from reports a recorded file and runs nothing: {', '.join(given)} would do nothing")
        args, goal, seeds, one_process, runs = recorded(a.recorded)
        print(f"{a.recorded}: {' '.join(args)}, to a 100-episode mean of {goal:g}, {len(seeds)} seeds "
              f"({seeds[0]}-{seeds[-1]})")
        report(seeds, one_process, iter(runs), None)
        return
    if not a.mode:
        p.error("give a mode at least (--mode \"--actors 2\"), or --from FILE")
    if a.one:
        one_process = earlier_one_process(a.one, a.seeds, a.args, a.goal)
    else:
        one_process = runs_of(a.launcher, ["--actors", "0"], a.args, a.seeds, a.goal)
    runs = ((mode, *runs_of(a.launcher, shlex.split(mode), a.args, a.seeds, a.goal)) for mode in a.mode
            for _ in range(a.runs))
    if a.out:
        with open(a.out, "w") as out:
            one, one_s, one_u = one_process
            print(json.dumps({"mode": "--actors 0", "run": 1, "args": a.args, "goal": a.goal, "steps": one,
                              "seconds": one_s, "unfinished": one_u}), file=out, flush=True)
            report(a.seeds, one_process, runs, out)
    else:
        report(a.seeds, one_process, runs, None)


def report(seeds, one_process, runs, out):
    """Prints one process's line (`one_process`: its steps, seconds and unfinished steps per seed), then each of
    `runs` ((mode, steps, seconds, unfinished) per seed, run as the iterator is drawn) against one process's env
    steps, writing each to `out` (an open file, or None) as it ends; then the first run of every later mode
    against the first mode's, seed by seed."""
    one, one_s, one_u = one_process
    m1 = median_steps(one, seeds)
    median = f"median {m1 / 1000:.1f} k" if math.isfinite(m1) else "no median (fewer than half reached)"
    print(f"one process: {sum(v is not None for v in one.values())}/{len(seeds)} seeds, {median}"
          f"{seconds_of(one_s, seeds)}{unfinished_of(one_u, one, seeds)}")
    rng = random.Random(0)
    resamples = [[rng.choice(seeds) for _ in seeds] for _ in range(2000)]
    blocks = [seeds[i : i + 10] for i in range(0, len(seeds), 10)]
    firsts, count = {}, {}
    for mode, steps, secs, unfinished in runs:
        count[mode] = count.get(mode, 0) + 1
        firsts.setdefault(mode, steps)
        if out:
            print(json.dumps({"mode": mode, "run": count[mode], "steps": steps, "seconds": secs,
                              "unfinished": unfinished}), file=out, flush=True)
        point = ratio(median_steps(steps, seeds), m1)
        ratios = (ratio(median_steps(steps, r), median_steps(one, r)) for r in resamples)
        print(
            f"{mode} (run {count[mode]}): {sum(v is not None for v in steps.values())}/{len(seeds)} seeds, "
            f"ratio {shown(point, '.3f')} ({interval(point, ratios)}); per block of ten seeds "
            f"{', '.join(shown(ratio(median_steps(steps, b), median_steps(one, b)), '.2f') for b in blocks)}"
            f"{seconds_of(secs, seeds)}{unfinished_of(unfinished, steps, seeds)}"
        )
    modes = list(firsts)
    for mode in modes[1:]:
        later, first = firsts[mode], firsts[modes[0]]
        point = ratio(median_steps(later, seeds), median_steps(first, seeds))
        ratios = (ratio(median_steps(later, r), median_steps(first, r)) for r in resamples)
        inf = lambda x: math.inf if x is None else x
        faster = sum(inf(later[s]) < inf(first[s]) for s in seeds)
        print(f"{mode} against {modes[0]} (first runs, seed by seed): ratio {shown(point, '.3f')} "
              f"({interval(point, ratios)}); fewer env steps on {faster} of {len(seeds)} seeds")


if __name__ == "__main__":
    main()
