#!/usr/bin/env bash
# Train every agent of the report with its Table-1 defaults on seeds 1-3 until
# the EMA of returns passes -75 (or the episode budget ends), one metrics file
# per run, two runs at a time (one per core).
#
#   scripts/sweep.sh [OUT_DIR] [ALGO...]      (default: runs/sweep, every algorithm)
#
# Then `python3 scripts/summarize.py OUT_DIR` prints the table of episodes to
# an EMA of -100 and -75 that the README quotes.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/sweep}
shift || true
algos=("$@")
[ ${#algos[@]} -gt 0 ] || algos=(dqn td-a2c mc-a2c reinforce sarsa q dqn-sarsa)
mkdir -p "$out"
cargo build --release -q -p launcher
jobs=()
for algo in "${algos[@]}"; do
  for seed in 1 2 3; do
    jobs+=("$algo $seed")
  done
done
printf '%s\n' "${jobs[@]}" | xargs -P 2 -L 1 bash -c '
  algo=$0 seed=$1
  case $algo in dqn|dqn-sarsa) episodes=2000 ;; *) episodes=1000 ;; esac
  ./target/release/launcher --actors 0 --algo "$algo" --seed "$seed" --episodes "$episodes" \
    --until-ema -75 --metrics "'"$out"'/$algo-s$seed.jsonl" -q && echo "done $algo seed $seed"'
