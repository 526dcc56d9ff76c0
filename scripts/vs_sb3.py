"""Ours beside Stable-Baselines3 end to end, in one run: CartPole-v1 or Acrobot-v1.

For seeds 1, 2, 3 (--seeds) it measures the env steps and wall seconds until
the mean return of the last 100 training episodes first reaches the goal
(CartPole-v1: 475, Gymnasium's reward threshold; Acrobot-v1: -100, the
project's goal) for
- Stable-Baselines3's agents (--sb3) with rl-baselines3-zoo's hyperparameters
  for that environment (CartPole-v1's below, Acrobot-v1's in
  scripts/sb3_peers.py), one PyTorch thread, stopped at the goal by a
  callback (scripts/sb3_peers.py's `run`, which this script shares);
- ours (--ours): `target/release/launcher --preset tuned --until-mean100 GOAL`
  in one process (`--actors 0`) and with actors: for CartPole-v1 two Python
  actors stepping Gymnasium (`--env gym:CartPole-v1 --actors 2`, the
  interpreter from --python, else $RL_PYTHON, else this one); for Acrobot-v1
  one and two of our own actors (`--actors 1`, `--actors 2`).

Then it prints a table: per agent and mode, the seeds that reached the goal,
the median env steps and wall seconds (a seed that missed counts as slower
than any that reached), and the ratios to the fastest SB3 agent (lowest
median wall seconds among those that reached on most seeds). Our wall
seconds are the whole command's (process start to exit, the actors'
start-up included); SB3's are from the start of `learn` to the goal, model
construction excluded, so the comparison favours SB3.

Optional and never run in CI: it needs Stable-Baselines3 and Gymnasium (they
pull PyTorch, a few GB) and, for CartPole's Python actors, our `rl_actor`
package. From the repository root, after `cargo build --release`:
    python3 -m venv target/sb3
    target/sb3/bin/pip install stable-baselines3 gymnasium -e python/
    target/sb3/bin/python scripts/vs_sb3.py --env cartpole-v1 --json target/vs_sb3_cartpole.json
    target/sb3/bin/python scripts/vs_sb3.py --env acrobot-v1 --sb3 a2c,ppo --ours a2c,ppo
SB3's DQN on CartPole trains 128 mini-batches per 256 env steps on a 256x256
network, about a minute per seed here; on Acrobot about 2 CPU minutes per
seed; the rest take seconds.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sb3_peers  # noqa: E402  (the shared SB3 runner)

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
LAUNCHER = os.path.join(ROOT, "target", "release", "launcher")


def linear(initial):
    """rl-zoo's `lin_<x>`: the value falls linearly from x to 0 over the
    training budget (SB3 passes the remaining progress, 1 -> 0)."""

    def schedule(progress_remaining):
        return progress_remaining * initial

    return schedule


# rl-baselines3-zoo's CartPole-v1 entries, from its hyperparams/ppo.yml (commit
# 208b6fd), dqn.yml (ce95481) and a2c.yml (c6c209e) (DLR-RM/rl-baselines3-zoo).
# Keys as in scripts/sb3_peers.py: `n_envs`, `normalize` and `n_timesteps`
# (rl-zoo's budget, which also sets the length of PPO's linear schedules and
# DQN's exploration) are rl-zoo's own; the rest goes to the SB3 algorithm.
CARTPOLE_ZOO = {
    "ppo": {
        "n_envs": 8,
        "normalize": False,
        "n_timesteps": 100_000,
        "policy": "MlpPolicy",
        "kwargs": dict(
            n_steps=32,
            batch_size=256,
            gae_lambda=0.8,
            gamma=0.98,
            n_epochs=20,
            ent_coef=0.0,
            learning_rate=linear(0.001),
            clip_range=linear(0.2),
        ),
    },
    "dqn": {
        "n_envs": 1,
        "normalize": False,
        "n_timesteps": 50_000,
        "policy": "MlpPolicy",
        "kwargs": dict(
            learning_rate=2.3e-3,
            batch_size=64,
            buffer_size=100_000,
            learning_starts=1000,
            gamma=0.99,
            target_update_interval=10,
            train_freq=256,
            gradient_steps=128,
            exploration_fraction=0.16,
            exploration_final_eps=0.04,
            policy_kwargs=dict(net_arch=[256, 256]),
        ),
    },
    "a2c": {
        "n_envs": 8,
        "normalize": False,
        "n_timesteps": 500_000,
        "policy": "MlpPolicy",
        "kwargs": dict(ent_coef=0.0),
    },
}


# Per environment: Gymnasium's id, the goal, rl-zoo's settings for SB3, and
# our modes (label -> the launcher's flags). A mode of Python actors needs
# `rl_actor` in the --python interpreter.
ENVS = {
    "cartpole-v1": {
        "id": "CartPole-v1",
        "goal": 475.0,
        "zoo": CARTPOLE_ZOO,
        "modes": {
            "1 process": ["--actors", "0", "--env", "cartpole-v1"],
            "2 Python actors": ["--actors", "2", "--env", "gym:CartPole-v1"],
        },
    },
    "acrobot-v1": {
        "id": sb3_peers.ENV_ID,
        "goal": sb3_peers.GOAL,
        "zoo": sb3_peers.ZOO,
        "modes": {
            "1 process": ["--actors", "0", "--env", "acrobot-v1"],
            "1 actor": ["--actors", "1", "--env", "acrobot-v1"],
            "2 actors": ["--actors", "2", "--env", "acrobot-v1"],
        },
    },
}


def python_modes(modes):
    return [m for m, flags in modes.items() if any(f.startswith("gym:") for f in flags)]


def ours(launcher, env, algo, mode, seed, episodes, python):
    """One run of our launcher; its row of figures."""
    goal = env["goal"]
    flags = env["modes"][mode]
    with tempfile.TemporaryDirectory() as d:
        metrics = os.path.join(d, "m.jsonl")
        cmd = [launcher, *flags, "--algo", algo, "--preset", "tuned", "--until-mean100", f"{goal:g}",
               "--seed", str(seed), "--episodes", str(episodes), "--metrics", metrics, "-q"]
        child_env = dict(os.environ, RL_PYTHON=python) if python else None
        start = time.perf_counter()
        subprocess.run(cmd, check=True, env=child_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wall = time.perf_counter() - start
        with open(metrics) as f:
            summary = json.loads(f.read().splitlines()[-1])["summary"]
    reached = summary["stopped"] == "until-mean100"
    return {
        "agent": f"ours {algo}",
        "mode": mode,
        "seed": seed,
        "goal_env_steps": summary["env_steps"] if reached else None,
        "goal_wall_s": wall if reached else None,
        "learner_wall_s": summary["wall_s"],
        "episodes": summary["episodes"],
        "best_mean100": summary.get("best_mean100"),
    }


def sb3(env, algo, seed, eval_episodes):
    zoo = env["zoo"][algo]
    r = sb3_peers.run(algo, seed, zoo["n_timesteps"], True, eval_episodes, env_id=env["id"], goal_return=env["goal"],
                      zoo=zoo)
    return {
        "agent": f"SB3 {algo.upper()}",
        "mode": f"{zoo['n_envs']} env{'s' if zoo['n_envs'] > 1 else ''}, 1 torch thread",
        "seed": seed,
        "goal_env_steps": r["goal_env_steps"],
        "goal_wall_s": r["goal_wall_s"],
        "goal_cpu_s": r["goal_cpu_s"],
        "episodes": r["episodes"],
        "best_mean100": r["best_mean100"],
        "budget": zoo["n_timesteps"],
        "env_steps_per_s": r["env_steps_per_s"],
    }


def median_or_none(xs):
    """Median with a missing value counted as larger than any present."""
    m = statistics.median(float("inf") if x is None else x for x in xs)
    return None if m == float("inf") else m


def groups(rows):
    out = {}
    for r in rows:
        out.setdefault((r["agent"], r["mode"]), []).append(r)
    return out


def table(rows):
    """Markdown table of the medians, with the ratios to the fastest SB3 agent."""
    stats = []
    for (agent, mode), rs in groups(rows).items():
        got = sum(r["goal_env_steps"] is not None for r in rs)
        steps = median_or_none([r["goal_env_steps"] for r in rs])
        wall = median_or_none([r["goal_wall_s"] for r in rs])
        stats.append((agent, mode, got, len(rs), steps, wall, rs))
    sb3_ok = [s for s in stats if s[0].startswith("SB3") and s[5] is not None]
    best = min(sb3_ok, key=lambda s: s[5]) if sb3_ok else None
    lines = [
        f"| agent | mode | reached | median env steps | median wall s | wall vs {best[0] if best else 'SB3'} | steps vs {best[0] if best else 'SB3'} | per seed (steps / s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for agent, mode, got, n, steps, wall, rs in stats:
        def cell(r):
            if r["goal_env_steps"] is not None:
                return f"{r['goal_env_steps']} / {r['goal_wall_s']:.2f}"
            best = r.get("best_mean100")
            return "—" if best is None else f"— (best {best:.0f})"

        per_seed = ", ".join(f"{r['seed']}: {cell(r)}" for r in rs)
        wall_ratio = f"1/{best[5] / wall:.0f}" if best and wall and agent.startswith("ours") else ("1" if best and agent == best[0] else "")
        if best and wall and agent.startswith("SB3") and agent != best[0]:
            wall_ratio = f"{wall / best[5]:.1f}×"
        steps_ratio = f"{steps / best[4]:.2f}×" if best and steps else ""
        lines.append(
            f"| {agent} | {mode} | {got}/{n} | {'—' if steps is None else f'{steps:.0f}'} | "
            f"{'—' if wall is None else f'{wall:.2f}'} | {wall_ratio} | {steps_ratio} | {per_seed} |"
        )
    return "\n".join(lines)


def python_with_rl_actor(python):
    """The interpreter for the Python actors, or None (with why) if it lacks rl_actor."""
    probe = subprocess.run([python, "-c", "import rl_actor, gymnasium"], capture_output=True, text=True)
    return (python, None) if probe.returncode == 0 else (None, probe.stderr.strip().splitlines()[-1:])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=list(ENVS), default="cartpole-v1", help="the environment (default cartpole-v1)")
    p.add_argument("--seeds", type=sb3_peers.parse_seeds, default=[1, 2, 3], help="e.g. 1,2,3 or 1-3 (default 1-3)")
    p.add_argument("--sb3", type=sb3_peers.parse_algos, default=["ppo", "a2c", "dqn"],
                   help="SB3 agents, comma list of ppo,a2c,dqn (default: all)")
    p.add_argument("--ours", default="mc-a2c,reinforce,td-a2c",
                   help="our agents (launcher --algo), comma list (default mc-a2c,reinforce,td-a2c)")
    p.add_argument("--launcher", default=LAUNCHER,
                   help="our launcher binary, with learner and actor beside it (default target/release/launcher)")
    p.add_argument("--episodes", type=int, default=3000, help="our episode budget per run (default 3000)")
    p.add_argument("--python", default=os.environ.get("RL_PYTHON") or sys.executable,
                   help="interpreter of the Python actors (default $RL_PYTHON, else this one)")
    p.add_argument("--no-python-actors", action="store_true", help="skip the modes of Python actors (CartPole-v1's)")
    p.add_argument("--eval-episodes", type=int, default=0,
                   help="greedy evaluation episodes after each SB3 run (default 0: none; it does not change the goal figures)")
    p.add_argument("--json", metavar="PATH", help="also write the rows, versions and command to PATH")
    a = p.parse_args()
    env = ENVS[a.env]
    if a.no_python_actors and not python_modes(env["modes"]):
        p.error(f"--no-python-actors: {a.env} has no mode of Python actors")

    if not os.path.exists(a.launcher):
        sys.exit(f"{a.launcher} is missing: run cargo build --release first")
    try:
        import torch
    except ImportError as e:
        sys.exit(f"vs_sb3.py needs stable-baselines3 and gymnasium ({e}); see its docstring")
    torch.set_num_threads(1)
    info = sb3_peers.versions()
    with_python = python_modes(env["modes"])
    modes = [m for m in env["modes"] if not (a.no_python_actors and m in with_python)]
    python = None
    if any(m in with_python for m in modes):
        python, why = python_with_rl_actor(a.python)
        if python is None:
            sys.exit(f"{a.python} cannot import rl_actor and gymnasium ({why}); pass --python, or --no-python-actors")
    load_start = os.getloadavg()[0]
    print(
        f"{env['id']} to a 100-episode mean of {env['goal']:g}, seeds {a.seeds}; Stable-Baselines3 {info['stable_baselines3']}, "
        f"Gymnasium {info['gymnasium']}, PyTorch {info['torch']} ({info['torch_threads']} thread), Python {info['python']}; "
        f"load average {load_start:.2f} on {os.cpu_count()} CPUs",
        flush=True,
    )

    rows = []

    def show(r):
        rows.append(r)
        got = r["goal_env_steps"]
        best = r.get("best_mean100")
        print(f"  {r['agent']} ({r['mode']}) seed {r['seed']}: "
              + (f"not reached (best 100-episode mean {best})" if got is None else f"{got} env steps, {r['goal_wall_s']:.2f} s"),
              flush=True)

    for algo in [x.strip() for x in a.ours.split(",") if x.strip()]:
        for mode in modes:
            for seed in a.seeds:
                show(ours(a.launcher, env, algo, mode, seed, a.episodes, python))
    for algo in a.sb3:
        for seed in a.seeds:
            show(sb3(env, algo, seed, a.eval_episodes))

    print()
    print(table(rows))
    if a.json:
        sb3_peers.write_json(a.json, "scripts/vs_sb3.py", env["goal"], info, load_start, rows)

if __name__ == "__main__":
    main()
