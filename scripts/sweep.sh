#!/usr/bin/env bash
# Train agents of the report on seeds 1-3 until the EMA of returns passes -75
# (or the episode budget ends: 2000 episodes for DQN, 1000 for the others, as
# the report trained), one metrics file per run, two runs at a time (one per
# core).
#
#   scripts/sweep.sh [OUT_DIR] [SPEC...]
#
# A SPEC is an algorithm, optionally with extra flags after a colon, commas
# inside a flag value kept: `dqn`, `dqn:--epsilon-decay=0.999`,
# `td-a2c:--hidden=128,128`. Without SPECs: every algorithm with Table 1's
# defaults, plus the report's variants quoted in the README. Then
# `python3 scripts/summarize.py OUT_DIR` prints the table.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/sweep}
shift || true
specs=("$@")
[ ${#specs[@]} -gt 0 ] || specs=(dqn dqn:--epsilon-decay=0.999 td-a2c td-a2c:--hidden=128,128 mc-a2c reinforce sarsa q dqn-sarsa)
mkdir -p "$out"
cargo build --release -q -p launcher
for spec in "${specs[@]}"; do
  for seed in 1 2 3; do
    echo "$spec $seed"
  done
done | xargs -P 2 -L 1 bash -c '
  spec=$0 seed=$1 out='"$out"'
  algo=${spec%%:*}
  flags=""; tag=""
  if [[ $spec == *:* ]]; then flags=${spec#*:}; tag=$(echo "$flags" | sed -e "s/--//g" -e "s/[=,]/-/g" -e "s/ /_/g"); tag="_${tag}"; fi
  case $algo in dqn|dqn-sarsa) episodes=2000 ;; *) episodes=1000 ;; esac
  ./target/release/launcher --actors 0 --algo "$algo" $flags --seed "$seed" --episodes "$episodes" \
    --until-ema -75 --metrics "$out/$algo$tag-s$seed.jsonl" -q && echo "done $spec seed $seed"'
