#!/usr/bin/env python3
"""Summarise a sweep (scripts/sweep.sh): for every agent configuration, the episode at
which the EMA of returns first reached -100 and -75 on each seed, and the wall
seconds it took.

    python3 scripts/summarize.py runs/sweep
"""
import json
import pathlib
import sys
from collections import defaultdict


def main() -> None:
    out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "runs/sweep")
    rows = defaultdict(dict)
    for path in sorted(out.glob("*.jsonl")):
        lines = path.read_text().splitlines()
        if not lines or '"summary"' not in lines[-1]:
            continue
        s = json.loads(lines[-1])["summary"]
        # The run's name without its seed: the algorithm and any variant flags.
        variant = path.stem.rsplit("-s", 1)[0]
        rows[variant][s["seed"]] = s

    def at(s, key, t):
        m = s[key][t]
        return f"{m['episode']} ({m['wall_s']:.1f} s)" if m else f"not in {s['episodes']}"

    print("| run | seed | EMA ≥ −100 at episode | EMA ≥ −75 at episode | best EMA | best mean100 | re-inits |")
    print("|---|---|---|---|---|---|---|")
    for algo, seeds in rows.items():
        for seed, s in sorted(seeds.items()):
            b100 = f"{s['best_mean100']:.1f}" if s["best_mean100"] is not None else "–"
            print(f"| {algo} | {seed} | {at(s, 'ema_reached', '-100')} | {at(s, 'ema_reached', '-75')} "
                  f"| {s['best_ema']:.1f} | {b100} | {s['reinitialisations']} |")


if __name__ == "__main__":
    main()
