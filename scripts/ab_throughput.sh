#!/bin/bash
# A/B of the learner's throughput with actors, two builds in one session:
#   scripts/ab_throughput.sh BASE_DIR NEW_DIR [ROUNDS]
# BASE_DIR and NEW_DIR hold a release build each (their launcher, learner and
# actor binaries: e.g. target/release of a `git worktree` of the older commit,
# built with CARGO_TARGET_DIR). For each round, each build and each agent, an
# 8-s run of `launcher --actors 2 --algo A --preset tuned --hidden 64,64`;
# prints the transitions the learner consumed per second of its clock (the
# summary's env_steps / wall_s), alternating the builds so that both see the
# same machine.
set -euo pipefail
base=$1 new=$2 rounds=${3:-3}
out=$(mktemp -d)
for round in $(seq 1 "$rounds"); do
  for side in base new; do
    dir=$base; [ "$side" = new ] && dir=$new
    for algo in td-a2c a2c; do
      m="$out/$side-$algo-$round.jsonl"
      "$dir/launcher" --actors 2 --algo "$algo" --preset tuned --hidden 64,64 --episodes 1000000 \
        --max-seconds 8 -q --metrics "$m" 2>/dev/null
      python3 -c "
import json, sys
s = json.loads(open(sys.argv[1]).read().splitlines()[-1])['summary']
print(sys.argv[2], sys.argv[3], sys.argv[4], round(s['env_steps'] / s['wall_s']))" "$m" "$side" "$algo" "$round"
    done
  done
done
rm -rf "$out"
