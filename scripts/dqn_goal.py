"""The stronger DQN's goal on Acrobot-v1, per seed: the final greedy policy after at most a budget of env steps,
and the env steps until the 100-episode training mean first reaches -100.

For each seed: one run of `launcher --actors 0 FLAGS` long enough to pass the budget finds the last episode E
whose cumulative env steps are within it (a run is deterministic, so its first E episodes are the same in any
run of that seed); a second run of exactly E episodes saves its final policy (`--save`), which
`launcher eval --weights F --json` plays for 100 greedy episodes from start states no training run used.

Usage (from the repository root, after `cargo build --release`):
    python3 scripts/dqn_goal.py [--seeds 41-50] [--budget 100000] [--jobs 2] -- --algo dqn --preset tuned-plus

`--jobs K` runs K seeds at once (each seed's runs are deterministic, so the rows do not depend on it).
`--checkpoints U` checkpoints the first run every U updates and resumes the second from its last checkpoint
at or before episode E instead of training it from the start: the same rows (a resumed run repeats byte for
byte; checked on seed 191 of tuned-plus), in about half the time.
With `--eval-every N` among the flags (and no `--checkpoints`: a resumed run keeps the best found before it, but
not its file), the policy those evaluations found best (`FILE.best`) is played from the same unseen start states
too (`best_greedy_mean`).
"""

import argparse
import concurrent.futures
import json
import os
import shutil
import statistics
import subprocess
import tempfile

from seedlist import seeds_of

LAUNCHER = os.path.join(os.path.dirname(__file__), "..", "target", "release", "launcher")


def train(flags, seed, episodes, metrics, save=None):
    cmd = [LAUNCHER, "--actors", "0", *flags, "--seed", str(seed), "--episodes", str(episodes),
           "--metrics", metrics, "-q"]
    if save:
        cmd += ["--save", save]
    subprocess.run(cmd, check=True)
    with open(metrics) as f:
        lines = [json.loads(line) for line in f]
    return [x for x in lines if "episode" in x and "return" in x], lines[-1]["summary"]


def one_seed(flags, seed, budget, d, checkpoints=0):
    probe = budget // 80
    ckpt = os.path.join(d, f"ckpt{seed}")
    while True:
        extra = ["--checkpoint-dir", ckpt, "--checkpoint-every", str(checkpoints), "--checkpoint-keep", "1000"]
        episodes, summary = train(flags + (extra if checkpoints else []), seed, probe,
                                  os.path.join(d, f"probe{seed}.jsonl"))
        if summary["env_steps"] > budget:
            break
        probe = probe * 3 // 2
        shutil.rmtree(ckpt, ignore_errors=True)
    within = [e for e in episodes if e["env_steps"] <= budget]
    last = within[-1]["episode"]
    reached = next((e["env_steps"] for e in episodes if e["mean100"] >= -100 and e["episode"] >= 100), None)
    policy = os.path.join(d, f"seed{seed}.policy")
    if checkpoints:
        # Resume from the newest checkpoint at or before episode `last` (a resumed run repeats byte for byte).
        for name in os.listdir(ckpt):
            if int(name.removeprefix("ckpt-").removesuffix(".rlck")) > last:
                os.remove(os.path.join(ckpt, name))
        resume = ["--checkpoint-dir", ckpt, "--resume"]
        _, summary = train(flags + resume, seed, last, os.path.join(d, f"run{seed}.jsonl"), save=policy)
        shutil.rmtree(ckpt, ignore_errors=True)
    else:
        _, summary = train(flags, seed, last, os.path.join(d, f"run{seed}.jsonl"), save=policy)
    ev = evaluate(policy, seed)
    row = {"seed": seed, "episodes": last, "env_steps": summary["env_steps"], "to_mean100_-100": reached,
           "greedy_mean": ev["mean"], "greedy_std": ev["std"]}
    if os.path.exists(policy + ".best"):
        # With --eval-every: the policy the periodic evaluations found best, played from the same unseen states.
        best = evaluate(policy + ".best", seed)
        row.update({"best_greedy_mean": best["mean"], "best_greedy_std": best["std"]})
    return row


def evaluate(policy, seed):
    out = subprocess.run([LAUNCHER, "eval", "--weights", policy, "--episodes", "100", "--seed", str(1000 + seed),
                          "--json"], check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="41-50")
    p.add_argument("--budget", type=int, default=100_000)
    p.add_argument("--jobs", type=int, default=1, help="seeds run at once (default 1)")
    p.add_argument("--checkpoints", type=int, default=0, metavar="UPDATES",
                   help="checkpoint the probe every UPDATES updates and resume the cut run from the last checkpoint "
                        "before it instead of training it again (the same rows, in about half the time; "
                        "default 0: train it again)")
    p.add_argument("flags", nargs=argparse.REMAINDER)
    a = p.parse_args()
    flags = [f for f in a.flags if f != "--"]
    rows = []
    with tempfile.TemporaryDirectory() as d:
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
            runs = [pool.submit(one_seed, flags, s, a.budget, d, a.checkpoints) for s in seeds_of(a.seeds)]
            for run in runs:
                rows.append(run.result())
                print(json.dumps(rows[-1]), flush=True)
    reach = [r["to_mean100_-100"] for r in rows]
    median = statistics.median(float("inf") if x is None else x for x in reach)
    print(json.dumps({"flags": " ".join(flags), "seeds": a.seeds, "budget": a.budget,
                      "greedy_mean_of_seeds": statistics.mean(r["greedy_mean"] for r in rows),
                      "greedy_median_of_seeds": statistics.median(r["greedy_mean"] for r in rows),
                      **({"best_greedy_mean_of_seeds": statistics.mean(r["best_greedy_mean"] for r in rows)}
                         if all("best_greedy_mean" in r for r in rows) else {}),
                      "median_steps_to_mean100_-100": None if median == float("inf") else median,
                      "reached": sum(x is not None for x in reach)}))


if __name__ == "__main__":
    main()
