"""The peers' figures: Stable-Baselines3 on Acrobot-v1 with rl-zoo's settings.

Measures, for SB3's DQN, A2C and PPO with rl-baselines3-zoo's Acrobot-v1
hyperparameters (below) and one PyTorch thread, per seed:
- the env steps and wall seconds until the mean return of the last 100
  training episodes first reaches -100 (the goal of `launcher bench`; the
  returns are the Monitor's, i.e. the raw environment rewards, also where
  rl-zoo normalises observations and rewards for the learner),
- env steps per second over the whole training run,
- the trained policy's greedy (deterministic) mean return over 100 episodes.

Training stops at the goal, as `launcher --until-mean100 -100` does, or at
--budget env steps (with --no-stop it always trains the whole budget). These
are the figures docs/performance.md quotes as the peers and `launcher bench`
prints as constants.

Optional and never run in CI: it needs Stable-Baselines3 and Gymnasium, which
pull PyTorch (a few GB). From the repository root:
    python3 -m venv target/sb3 && target/sb3/bin/pip install stable-baselines3 gymnasium
    nice -n 19 target/sb3/bin/python scripts/sb3_peers.py --algos a2c,ppo --seeds 1,2,3
    nice -n 19 target/sb3/bin/python scripts/sb3_peers.py --algos dqn --seeds 1 --json target/dqn.json
DQN does about 300 env steps per CPU second on this project's machine kind
(one gradient step of batch 128 per env step), so a seed takes about 2 CPU
minutes, and more wall time on a loaded machine; A2C and PPO take seconds.
The table gives CPU seconds beside wall seconds because the CPU time is the
figure that other work on the machine changes least.
"""

import argparse
import collections
import datetime
import json
import os
import platform
import statistics
import sys
import time

from seedlist import seeds_of

ENV_ID = "Acrobot-v1"
GOAL = -100.0
WINDOW = 100

# rl-baselines3-zoo's Acrobot-v1 entries, copied from its hyperparams/dqn.yml,
# hyperparams/a2c.yml and hyperparams/ppo.yml (DLR-RM/rl-baselines3-zoo, commit
# 22e3ff2 of 2026-04-23). `n_envs`, `normalize` (VecNormalize of observations
# and rewards, with the algorithm's gamma) and `n_timesteps` (rl-zoo's training
# budget, the default --budget here) are rl-zoo's own keys; `policy` and the
# rest are passed to the SB3 algorithm. Every setting not listed is SB3's default.
ZOO = {
    "dqn": {
        "n_envs": 1,
        "normalize": False,
        "n_timesteps": 100_000,
        "policy": "MlpPolicy",
        "kwargs": dict(
            learning_rate=6.3e-4,
            batch_size=128,
            buffer_size=50_000,
            learning_starts=0,
            gamma=0.99,
            target_update_interval=250,
            train_freq=4,
            gradient_steps=-1,
            exploration_fraction=0.12,
            exploration_final_eps=0.1,
            policy_kwargs=dict(net_arch=[256, 256]),
        ),
    },
    "a2c": {
        "n_envs": 16,
        "normalize": True,
        "n_timesteps": 500_000,
        "policy": "MlpPolicy",
        "kwargs": dict(ent_coef=0.0),
    },
    "ppo": {
        "n_envs": 16,
        "normalize": True,
        "n_timesteps": 1_000_000,
        "policy": "MlpPolicy",
        "kwargs": dict(n_steps=256, gae_lambda=0.94, gamma=0.99, n_epochs=4, ent_coef=0.0),
    },
}


def parse_seeds(text):
    """`1,2,3` or `1-3` (or a mix) to a list of ints (scripts/seedlist.py), for argparse."""
    try:
        seeds = seeds_of(text)
    except ValueError:
        seeds = []
    if not seeds:
        raise argparse.ArgumentTypeError(f"bad seeds {text!r} (want e.g. 1,2,3 or 1-3)")
    return seeds


def parse_algos(text):
    algos = [a.strip().lower() for a in text.split(",") if a.strip()]
    unknown = [a for a in algos if a not in ZOO]
    if unknown or not algos:
        raise argparse.ArgumentTypeError(f"unknown algos {unknown or text!r}; choose from {','.join(ZOO)}")
    return algos


def positive_int(text):
    try:
        n = int(float(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of env steps: {text!r}")
    if n <= 0:
        raise argparse.ArgumentTypeError(f"the budget must be positive, got {text!r}")
    return n


def run(algo, seed, budget, stop_at_goal, eval_episodes, env_id=ENV_ID, goal_return=GOAL, zoo=None):
    """Train one seed; return its row of figures. `env_id`, `goal_return` and
    `zoo` (one entry of a table like ZOO) default to Acrobot-v1's;
    scripts/vs_sb3.py passes CartPole-v1's."""
    from stable_baselines3 import A2C, DQN, PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecNormalize

    zoo = zoo or ZOO[algo]
    kwargs = zoo["kwargs"]
    gamma = kwargs.get("gamma", 0.99)

    env = make_vec_env(env_id, n_envs=zoo["n_envs"], seed=seed)  # each env in a Monitor
    if zoo["normalize"]:
        env = VecNormalize(env, gamma=gamma)

    class Goal(BaseCallback):
        """Watches the Monitor's episode returns for the first 100-episode mean >= goal_return."""

        def __init__(self):
            super().__init__()
            self.returns = collections.deque(maxlen=WINDOW)
            self.episodes = 0
            self.best_mean = None
            self.start = (0.0, 0.0)
            self.steps = None
            self.wall_s = None
            self.cpu_s = None

        def _on_training_start(self):
            self.start = (time.perf_counter(), time.process_time())

        def _on_step(self):
            for info in self.locals["infos"]:
                ep = info.get("episode")
                if ep is None:
                    continue
                self.episodes += 1
                self.returns.append(float(ep["r"]))
                if len(self.returns) == WINDOW:
                    mean = sum(self.returns) / WINDOW
                    self.best_mean = mean if self.best_mean is None else max(self.best_mean, mean)
                if (
                    self.steps is None
                    and len(self.returns) == WINDOW
                    and sum(self.returns) / WINDOW >= goal_return
                ):
                    self.steps = self.num_timesteps
                    self.wall_s = time.perf_counter() - self.start[0]
                    self.cpu_s = time.process_time() - self.start[1]
            return not (stop_at_goal and self.steps is not None)

    cls = {"dqn": DQN, "a2c": A2C, "ppo": PPO}[algo]
    model = cls(zoo["policy"], env, seed=seed, verbose=0, device="cpu", **kwargs)
    goal = Goal()
    start, start_cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=budget, callback=goal)
    train_s, train_cpu_s = time.perf_counter() - start, time.process_time() - start_cpu
    steps = model.num_timesteps

    # Greedy evaluation on a fresh env, with the training env's observation
    # statistics frozen and the raw rewards (as rl-zoo evaluates).
    eval_env = make_vec_env(env_id, n_envs=1, seed=seed + 10_000)
    if zoo["normalize"]:
        eval_env = VecNormalize(eval_env, gamma=gamma, training=False, norm_reward=False)
        eval_env.obs_rms = env.obs_rms.copy()
    mean, std = (
        evaluate_policy(model, eval_env, n_eval_episodes=eval_episodes, deterministic=True)
        if eval_episodes > 0
        else (float("nan"), float("nan"))
    )
    return {
        "algo": algo,
        "seed": seed,
        "n_envs": zoo["n_envs"],
        "goal_env_steps": goal.steps,
        "goal_wall_s": goal.wall_s,
        "goal_cpu_s": goal.cpu_s,
        "env_steps": steps,
        "episodes": goal.episodes,
        "best_mean100": goal.best_mean,
        "train_wall_s": train_s,
        "train_cpu_s": train_cpu_s,
        "env_steps_per_s": steps / train_s,
        "env_steps_per_cpu_s": steps / max(train_cpu_s, 1e-9),
        "greedy_mean": float(mean),
        "greedy_std": float(std),
        "eval_episodes": eval_episodes,
    }


def fmt(x, spec, none="—"):
    return none if x is None else format(x, spec)


def print_table(rows):
    """Per seed, then per algorithm. "cpu s" is the process's CPU time: on a
    machine shared with other work it is the figure that the others' load
    changes least."""
    print(
        f"{'algo':<5} {'seed':>4} {'envs':>4}  {'goal steps':>10}  {'goal s':>7}  {'goal cpu s':>10}  "
        f"{'steps':>8}  {'train s':>8}  {'steps/s':>8}  {'steps/cpu s':>11}  {'greedy mean ± std':>18}"
    )
    for r in rows:
        greedy = f"{r['greedy_mean']:.1f} ± {r['greedy_std']:.1f}"
        print(
            f"{r['algo']:<5} {r['seed']:>4} {r['n_envs']:>4}  {fmt(r['goal_env_steps'], 'd'):>10}  "
            f"{fmt(r['goal_wall_s'], '.1f'):>7}  {fmt(r['goal_cpu_s'], '.1f'):>10}  {r['env_steps']:>8}  "
            f"{r['train_wall_s']:>8.1f}  {r['env_steps_per_s']:>8.0f}  {r['env_steps_per_cpu_s']:>11.0f}  {greedy:>18}"
        )
    for algo in dict.fromkeys(r["algo"] for r in rows):
        rs = [r for r in rows if r["algo"] == algo]
        got = [r for r in rs if r["goal_env_steps"] is not None]
        line = f"{algo}: reached {len(got)}/{len(rs)}"
        if got:
            s = [r["goal_env_steps"] for r in got]
            w = [r["goal_wall_s"] for r in got]
            c = [r["goal_cpu_s"] for r in got]
            line += (
                f", goal env steps {min(s)}–{max(s)}, goal s {min(w):.1f}–{max(w):.1f}"
                f" (cpu {min(c):.1f}–{max(c):.1f})"
            )
        rate = statistics.median(r["env_steps_per_s"] for r in rs)
        cpu_rate = statistics.median(r["env_steps_per_cpu_s"] for r in rs)
        greedy = statistics.mean(r["greedy_mean"] for r in rs)
        line += f", median env steps/s {rate:.0f} (per cpu s {cpu_rate:.0f}), greedy mean {greedy:.1f}"
        print(line)


def versions():
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gymnasium.__version__,
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algos", type=parse_algos, default=list(ZOO), help="comma list of dqn,a2c,ppo (default: all)")
    p.add_argument("--seeds", type=parse_seeds, default=[1, 2, 3], help="e.g. 1,2,3 or 1-3 (default 1-3)")
    p.add_argument(
        "--budget",
        type=positive_int,
        default=None,
        help="env steps at most per run (default: rl-zoo's n_timesteps: dqn 1e5, a2c 5e5, ppo 1e6)",
    )
    p.add_argument("--no-stop", action="store_true", help="train the whole budget instead of stopping at the goal")
    p.add_argument("--eval-episodes", type=positive_int, default=100, help="greedy evaluation episodes (default 100)")
    p.add_argument("--json", metavar="PATH", help="also write the rows, versions and command to PATH")
    a = p.parse_args()

    try:
        import gymnasium  # noqa: F401
        import stable_baselines3  # noqa: F401
        import torch
    except ImportError as e:
        sys.exit(f"sb3_peers.py needs stable-baselines3 and gymnasium ({e}); see the install line in its docstring")
    torch.set_num_threads(1)
    info = versions()
    print(
        f"Stable-Baselines3 {info['stable_baselines3']}, Gymnasium {info['gymnasium']}, "
        f"PyTorch {info['torch']} ({info['torch_threads']} thread), Python {info['python']}; "
        f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs"
    )
    load_start = os.getloadavg()[0]

    rows = []
    for algo in a.algos:
        budget = a.budget or ZOO[algo]["n_timesteps"]
        for seed in a.seeds:
            rows.append(run(algo, seed, budget, not a.no_stop, a.eval_episodes))
            r = rows[-1]
            print(
                f"  {algo} seed {seed}: goal at {fmt(r['goal_env_steps'], 'd')} env steps, "
                f"{r['env_steps_per_s']:.0f} steps/s, greedy {r['greedy_mean']:.1f}",
                flush=True,
            )
    print_table(rows)
    if a.json:
        write_json(a.json, "scripts/sb3_peers.py", GOAL, info, load_start, rows)


def write_json(path, script, goal, info, load_start, rows):
    """The run's record: date, command, goal, versions, the machine's load, the rows."""
    doc = {
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join([script, *sys.argv[1:]]),
        "goal": goal,
        "versions": info,
        "cpus": os.cpu_count(),
        "load_average_1min": {"start": load_start, "end": os.getloadavg()[0]},
        "rows": rows,
    }
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
