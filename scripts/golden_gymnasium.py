#!/usr/bin/env python3
"""Record golden trajectories of Gymnasium's Acrobot-v1, MountainCar-v0 and CartPole-v1.

Purpose
    The Rust ports in ``rlcore/src/env/`` claim to reproduce Gymnasium's
    classic-control environments step for step. This script produces the
    reference data that ``rlcore/tests/golden.rs`` checks them against: for a
    fixed set of start states and action sequences it steps the real
    Gymnasium environments and records every transition.

How to run
    pip install gymnasium          # the recorded files name the version used
    python3 scripts/golden_gymnasium.py            # from the workspace root
    python3 scripts/golden_gymnasium.py --out-dir some/dir
    python3 scripts/golden_gymnasium.py --envs CartPole-v1   # one file only

    The output is deterministic: no clock, no unseeded randomness; running it
    twice with the same gymnasium/numpy/libm gives identical files.

What it writes
    ``rlcore/tests/golden/acrobot_v1.jsonl``,
    ``rlcore/tests/golden/mountaincar_v0.jsonl`` and
    ``rlcore/tests/golden/cartpole_v1.jsonl``, JSON lines, three kinds:

    * first line, the header:
      ``{"kind": "header", "env": ..., "gymnasium": ..., "numpy": ...,
      "python": ..., "generator": ...}``
    * one ``{"kind": "episode", "episode": i, "name": ..., "policy": ...,
      "start": [...], "steps": n, "terminated": b, "truncated": b,
      "complete": b, "robust": b}`` line before the steps of each episode.
      ``complete`` says whether it was run until it ended (otherwise only its
      first ``steps`` steps were recorded). ``robust`` (Acrobot) says whether
      the outcome (length, terminated, truncated) is unchanged and the
      trajectory stays within 1e-6 when the start state is perturbed by
      +-1e-9, i.e. whether a port may be expected to follow the whole episode
      from its start despite the chaotic dynamics. MountainCar episodes are
      not chaotic and are all marked robust. CartPole (an inverted pendulum,
      unstable under replayed actions: a difference of 1e-9 grows past 1e-6
      in about 90 steps) gets the same check with every component compared
      plainly.
    * ``{"kind": "probe", "s": ..., "a": ..., ...}`` lines: single steps from
      random states (numpy seed fixed) with every action, same fields as a
      step line without ``episode`` and ``t``; they come after the episodes.
    * one ``{"kind": "step", "episode": i, "t": t, "s": [...], "a": a,
      "s2": [...], "obs": [...], "r": r, "term": b, "trunc": b}`` line per
      step: physical state before, action, state after, the float32
      observation (as the exact float64 value of each float32), reward,
      terminated, truncated (the TimeLimit wrapper's flag).

    Floats are written with ``json.dumps`` (Python's shortest round-trip
    ``repr``), so every float64 is recorded exactly.

Start states are set with ``env.unwrapped.state = ...`` right after
``env.reset(seed=...)``; episodes started from ``reset`` keep Gymnasium's own
float32 start state.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

PI = math.pi
ACROBOT_MAX_STEPS = 500
MOUNTAINCAR_MAX_STEPS = 200
CARTPOLE_MAX_STEPS = 500


# --------------------------------------------------------------------------
# Action sequences ("policies"). Each is a function (state, t) -> action; the
# stochastic ones draw from a numpy Generator with a fixed seed, created anew
# for every episode so that episodes do not depend on each other.


def constant(a: int):
    return lambda s, t: a


def alternating(period: int = 1):
    """0 for `period` steps, then 2 for `period` steps, and so on."""
    return lambda s, t: 0 if (t // period) % 2 == 0 else 2


def random_actions(seed: int, n: int = 3):
    rng = np.random.default_rng(seed)
    return lambda s, t: int(rng.integers(0, n))


def alternating_cartpole(period: int = 1):
    """Push left for `period` steps, then right for `period` steps, and so on."""
    return lambda s, t: (t // period) % 2


def acrobot_pump(s, t):
    """Torque in the direction the second joint moves: pumps energy in."""
    return 2 if s[3] > 0 else 0


def mountaincar_pump(s, t):
    """Push in the direction of motion: the classic energy-pumping policy."""
    return 2 if s[1] > 0 else 0


def cartpole_balance(s, t):
    """Push toward the side the pole falls to: balances for the whole 500 steps."""
    return 1 if s[2] + 0.5 * s[3] > 0 else 0


def cartpole_drift(s, t):
    """Balance the pole but let the cart run off the track (ends at |x| > 2.4)."""
    return 1 if s[2] + 0.5 * s[3] + 0.05 > 0 else 0


def make_policy(spec):
    kind = spec[0]
    if kind == "const":
        return constant(spec[1])
    if kind == "alt":
        return alternating(spec[1])
    if kind == "random":
        return random_actions(spec[1])
    if kind == "random2":
        return random_actions(spec[1], 2)
    if kind == "alt2":
        return alternating_cartpole(spec[1])
    if kind == "balance-cartpole":
        return cartpole_balance
    if kind == "drift-cartpole":
        return cartpole_drift
    if kind == "pump-acrobot":
        return acrobot_pump
    if kind == "pump-mountaincar":
        return mountaincar_pump
    raise ValueError(f"unknown policy {spec!r}")


def policy_name(spec) -> str:
    return "-".join(str(x) for x in spec)


# --------------------------------------------------------------------------
# Rollouts


def floats(xs) -> list[float]:
    return [float(x) for x in xs]


def rollout(env, start, policy_spec, max_steps, reset_seed=0):
    """Run one episode; `start` None keeps the state drawn by reset.

    Returns (start state, list of step records, terminated, truncated).
    """
    env.reset(seed=reset_seed)
    if start is not None:
        env.unwrapped.state = np.array(start, dtype=np.float64)
    start_state = floats(env.unwrapped.state)
    policy = make_policy(policy_spec)
    steps = []
    terminated = truncated = False
    for t in range(max_steps):
        s = floats(env.unwrapped.state)
        a = int(policy(s, t))
        obs, r, terminated, truncated, _ = env.step(a)
        steps.append(
            {
                "s": s,
                "a": a,
                "s2": floats(env.unwrapped.state),
                "obs": floats(obs),
                "r": float(r),
                "term": bool(terminated),
                "trunc": bool(truncated),
            }
        )
        if terminated or truncated:
            break
    return start_state, steps, bool(terminated), bool(truncated)


def replay(env, start, actions):
    """States visited from `start` under the fixed `actions`, and the outcome."""
    env.reset(seed=0)
    env.unwrapped.state = np.array(start, dtype=np.float64)
    states = []
    term = trunc = False
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        states.append(floats(env.unwrapped.state))
        if term or trunc:
            break
    return states, bool(term), bool(trunc)


def angle_diff(a: float, b: float) -> float:
    d = math.fmod(a - b, 2 * PI)
    return min(abs(d), 2 * PI - abs(d))


def acrobot_dev(x, y) -> float:
    return max(
        angle_diff(x[0], y[0]),
        angle_diff(x[1], y[1]),
        abs(x[2] - y[2]),
        abs(x[3] - y[3]),
    )


def plain_dev(x, y) -> float:
    return max(abs(a - b) for a, b in zip(x, y))


def robust(env, start, steps, terminated, truncated, dev=acrobot_dev) -> bool:
    """Same outcome and a close trajectory under +-1e-9 start perturbations."""
    actions = [st["a"] for st in steps]
    ref = [st["s2"] for st in steps]
    for i in range(len(start)):
        for sign in (1.0, -1.0):
            pert = list(start)
            pert[i] += sign * 1e-9
            states, term, trunc = replay(env, pert, actions)
            if len(states) != len(ref) or term != terminated or trunc != truncated:
                return False
            for x, y in zip(states, ref):
                if dev(x, y) > 1e-6:
                    return False
    return True


# --------------------------------------------------------------------------
# Episode lists: (name, start state or None for reset(seed), reset seed,
# policy, steps to record or None for the whole episode)


def acrobot_episodes():
    eps = []
    # Whole episodes from Gymnasium's own reset distribution.
    # (Kept to a few so that the file stays small; 500 steps are ~190 kB.)
    eps.append(("reset0-rest", None, 0, ("const", 1), None))
    eps.append(("reset3-push-right", None, 3, ("const", 2), None))
    eps.append(("zero-state-rest", [0.0, 0.0, 0.0, 0.0], 0, ("const", 1), None))
    for seed in (0, 1, 2, 5):
        eps.append((f"reset{seed}-pump", None, seed, ("pump-acrobot",), None))
    eps.append(("reset6-random", None, 6, ("random", 6), None))
    # The first steps only.
    eps.append(("reset4-push-left", None, 4, ("const", 0), 60))
    eps.append(("reset7-alternating", None, 7, ("alt", 1), 60))
    eps.append(("reset8-alternating-5", None, 8, ("alt", 5), 60))

    # Short segments from states far from rest.
    far = [
        ("large-angles", [3.0, -3.0, 0.0, 0.0]),
        ("large-angles-2", [-2.5, 2.9, 1.0, -1.0]),
        ("near-upright", [3.1, 0.05, 0.0, 0.0]),
        ("vel-near-bounds", [0.5, -0.5, 4 * PI - 0.01, -9 * PI + 0.01]),
        ("vel-at-bounds", [0.0, 0.0, 4 * PI, 9 * PI]),
        ("vel-at-neg-bounds", [1.0, 1.0, -4 * PI, -9 * PI]),
        ("vel-beyond-bounds", [0.0, 0.0, 15.0, 30.0]),
        ("angles-beyond-pi", [4.0, -4.0, 0.0, 0.0]),
        ("angles-far-beyond-pi", [7.0, -10.0, 1.0, 2.0]),
        ("wrap-theta1-up", [PI - 0.01, 0.0, 3.0, 0.0]),
        ("wrap-theta1-down", [-PI + 0.01, 0.0, -3.0, 0.0]),
        ("wrap-theta2", [0.0, PI - 0.001, 0.0, 8.0]),
        ("wrap-both", [PI - 0.05, -PI + 0.05, 5.0, -12.0]),
        ("clip-spin", [0.0, 0.0, 12.0, 27.0]),
        ("just-below-goal", [2.2, 0.3, 1.5, 1.0]),
        ("just-below-goal-2", [-2.3, -0.2, -1.2, -2.0]),
        ("at-goal-height", [PI, 0.0, 0.0, 0.0]),
    ]
    for i, (name, start) in enumerate(far):
        for spec in (("const", 0), ("const", 1), ("const", 2), ("random", 100 + i)):
            eps.append((f"{name}-{policy_name(spec)}", start, 0, spec, 12))
    return eps


def mountaincar_episodes():
    eps = []
    for seed in (0, 1, 2):
        eps.append((f"reset{seed}-idle", None, seed, ("const", 1), None))
    eps.append(("reset3-push-right", None, 3, ("const", 2), None))
    eps.append(("reset4-push-left", None, 4, ("const", 0), None))
    for seed in (0, 1, 2, 5, 8):
        eps.append((f"reset{seed}-pump", None, seed, ("pump-mountaincar",), None))
    eps.append(("reset6-random", None, 6, ("random", 6), None))
    eps.append(("reset7-alternating", None, 7, ("alt", 1), None))
    eps.append(("reset9-alternating-10", None, 9, ("alt", 10), None))
    eps.append(("bottom-pump", [-math.pi / 6, 0.0], 0, ("pump-mountaincar",), None))

    far = [
        ("left-wall", [-1.19, -0.05]),
        ("at-left-wall", [-1.2, 0.0]),
        ("at-left-wall-moving-left", [-1.2, -0.01]),
        ("max-speed-left", [-0.9, -0.07]),
        ("max-speed-right", [0.2, 0.07]),
        ("beyond-max-speed", [-0.5, 0.1]),
        ("just-before-goal", [0.49, 0.01]),
        ("just-before-goal-slow", [0.4999, 0.0005]),
        ("at-goal-moving-left", [0.5, -0.001]),
        ("at-goal-resting", [0.5, 0.0]),
        ("right-bound", [0.59, 0.06]),
        ("beyond-right-bound", [0.7, 0.0]),
        ("beyond-left-bound", [-1.3, 0.02]),
    ]
    for i, (name, start) in enumerate(far):
        for spec in (("const", 0), ("const", 1), ("const", 2), ("random", 200 + i)):
            eps.append((f"{name}-{policy_name(spec)}", start, 0, spec, 30))
    return eps


def cartpole_episodes():
    eps = []
    # Whole episodes from Gymnasium's own reset distribution.
    for seed in (0, 1):
        eps.append((f"reset{seed}-balance", None, seed, ("balance-cartpole",), None))
    eps.append(("reset3-drift", None, 3, ("drift-cartpole",), None))
    eps.append(("reset2-drift", None, 2, ("drift-cartpole",), None))
    for seed in (4, 5, 6):
        eps.append((f"reset{seed}-random", None, seed, ("random2", seed), None))
    eps.append(("reset7-push-left", None, 7, ("const", 0), None))
    eps.append(("reset8-push-right", None, 8, ("const", 1), None))
    eps.append(("reset9-alternating", None, 9, ("alt2", 1), None))
    eps.append(("reset10-alternating-3", None, 10, ("alt2", 3), None))
    eps.append(("zero-state-balance", [0.0, 0.0, 0.0, 0.0], 0, ("balance-cartpole",), None))

    far = [
        ("near-right-edge", [2.35, 1.0, 0.0, 0.0]),
        ("near-left-edge", [-2.35, -1.0, 0.0, 0.0]),
        ("at-right-edge", [2.4, 0.0, 0.0, 0.0]),
        ("near-angle-limit", [0.0, 0.0, 0.2, 0.5]),
        ("near-neg-angle-limit", [0.0, 0.0, -0.2, -0.5]),
        ("fast-cart", [0.0, 8.0, 0.05, -2.0]),
        ("spinning-pole", [0.5, -0.5, 0.1, 6.0]),
        ("beyond-thresholds", [3.0, 0.0, 0.5, 0.0]),
    ]
    for i, (name, start) in enumerate(far):
        for spec in (("const", 0), ("const", 1), ("random2", 300 + i)):
            eps.append((f"{name}-{policy_name(spec)}", start, 0, spec, 30))
    return eps


def acrobot_probe_states():
    """Random states over the whole state space, and some beyond it."""
    rng = np.random.default_rng(12345)
    inside = rng.uniform(
        [-PI, -PI, -4 * PI, -9 * PI], [PI, PI, 4 * PI, 9 * PI], size=(140, 4)
    )
    beyond = rng.uniform(
        [-3 * PI, -3 * PI, -6 * PI, -14 * PI], [3 * PI, 3 * PI, 6 * PI, 14 * PI],
        size=(40, 4),
    )
    return [floats(x) for x in np.concatenate([inside, beyond])]


def cartpole_probe_states():
    """Random states over the non-terminal region, and some beyond it."""
    rng = np.random.default_rng(24680)
    inside = rng.uniform([-2.4, -3.0, -0.21, -3.5], [2.4, 3.0, 0.21, 3.5], size=(250, 4))
    beyond = rng.uniform([-4.8, -10.0, -0.8, -10.0], [4.8, 10.0, 0.8, 10.0], size=(50, 4))
    return [floats(x) for x in np.concatenate([inside, beyond])]


def mountaincar_probe_states():
    rng = np.random.default_rng(54321)
    inside = rng.uniform([-1.2, -0.07], [0.6, 0.07], size=(250, 2))
    near_goal = rng.uniform([0.45, -0.01], [0.55, 0.01], size=(50, 2))
    return [floats(x) for x in np.concatenate([inside, near_goal])]


# --------------------------------------------------------------------------


def write_file(
    path: Path, env_id: str, episodes, probes, max_steps: int, dev, n_actions: int = 3
):
    """`dev` is the state distance of the robustness check, None for an env
    whose episodes are all robust."""
    env = gym.make(env_id, disable_env_checker=True)
    lines = [
        {
            "kind": "header",
            "env": env_id,
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
            "generator": "scripts/golden_gymnasium.py",
        }
    ]
    for i, (name, start, seed, spec, n) in enumerate(episodes):
        limit = max_steps if n is None else n
        start_state, steps, term, trunc = rollout(env, start, spec, limit, seed)
        complete = term or trunc
        is_robust = (
            robust(env, start_state, steps, term, trunc, dev) if dev else True
        )
        lines.append(
            {
                "kind": "episode",
                "episode": i,
                "name": name,
                "policy": policy_name(spec),
                "start": start_state,
                "steps": len(steps),
                "terminated": term,
                "truncated": trunc,
                "complete": complete,
                "robust": is_robust,
            }
        )
        for t, st in enumerate(steps):
            lines.append({"kind": "step", "episode": i, "t": t, **st})
    for state in probes:
        for a in range(n_actions):
            _, steps, _, _ = rollout(env, state, ("const", a), 1)
            lines.append({"kind": "probe", **steps[0]})
    env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as f:
        for obj in lines:
            f.write(json.dumps(obj, separators=(",", ":")) + "\n")
    n_eps = len(episodes)
    n_steps = sum(1 for o in lines if o["kind"] == "step")
    n_robust = sum(1 for o in lines if o["kind"] == "episode" and o["robust"])
    print(
        f"{path}: {n_eps} episodes ({n_robust} robust), {n_steps} steps, "
        f"{n_actions * len(probes)} probes, {path.stat().st_size} bytes",
        file=sys.stderr,
    )


# Per env: file name, episodes, probe states, time limit, the distance of the
# robustness check (None: every episode is robust) and the number of actions.
FILES = {
    "Acrobot-v1": (
        "acrobot_v1.jsonl", acrobot_episodes, acrobot_probe_states, ACROBOT_MAX_STEPS, acrobot_dev, 3
    ),
    "MountainCar-v0": (
        "mountaincar_v0.jsonl", mountaincar_episodes, mountaincar_probe_states, MOUNTAINCAR_MAX_STEPS, None, 3
    ),
    "CartPole-v1": (
        "cartpole_v1.jsonl", cartpole_episodes, cartpole_probe_states, CARTPOLE_MAX_STEPS, plain_dev, 2
    ),
}


def main() -> None:
    root = Path(__file__).resolve().parent.parent
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out-dir",
        type=Path,
        default=root / "rlcore" / "tests" / "golden",
        help="directory for the .jsonl files (default: rlcore/tests/golden)",
    )
    parser.add_argument(
        "--envs",
        default=",".join(FILES),
        help=f"comma list of the envs to record (default: all of {','.join(FILES)})",
    )
    args = parser.parse_args()
    wanted = [e.strip() for e in args.envs.split(",") if e.strip()]
    unknown = [e for e in wanted if e not in FILES]
    if unknown or not wanted:
        parser.error(f"unknown envs {unknown or args.envs!r}; choose from {','.join(FILES)}")
    for env_id in wanted:
        file, episodes, probes, max_steps, dev, n_actions = FILES[env_id]
        write_file(args.out_dir / file, env_id, episodes(), probes(), max_steps, dev, n_actions)


if __name__ == "__main__":
    main()
