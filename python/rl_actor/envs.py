"""Which Gymnasium environment to step for a run spec's env name, and the
checks on what it gives back.

Names: ``gym:<Id>`` is ``gymnasium.make("<Id>")``; the built-in spellings map
to their Gymnasium twins (``acrobot-v1`` → ``Acrobot-v1``, ``mountaincar-v0``
→ ``MountainCar-v0``). ``--gym-module M`` imports ``M`` first, so an env a
user's module registers exists. The observation space must be a 1-D ``Box``
of at most ``OBS_MAX`` values and the action space ``Discrete``.

Seeds: environment ``e`` of actor ``I`` in a run with seed ``S`` is reset
first with the seed ``numpy.random.SeedSequence([S, I, e]).generate_state(1)``
(one u32) and later without a seed, continuing its own generator. This is
this package's own derivation; it does not reproduce the Rust actor's
start states.

Every observation is checked (shape ``(obs_dim,)``, finite values), and so
is every reward: a fault is an :class:`EnvError` naming the env id and the
step.
"""

from __future__ import annotations

import importlib

import numpy as np

from .spec import OBS_MAX

BUILTIN = {"acrobot-v1": "Acrobot-v1", "mountaincar-v0": "MountainCar-v0", "cartpole-v1": "CartPole-v1"}


class EnvError(RuntimeError):
    """An environment that cannot be made, has the wrong spaces, or returned a bad value."""


def gym_id(name: str) -> str:
    """The Gymnasium id for a run spec's env name."""
    if name.startswith("gym:"):
        gid = name[len("gym:") :]
        if not gid:
            raise EnvError(f"{name!r}: no Gymnasium id after 'gym:'")
        return gid
    if name in BUILTIN:
        return BUILTIN[name]
    raise EnvError(f"unknown environment {name!r}: use gym:<Id> or one of {', '.join(BUILTIN)}")


def import_modules(modules: list[str]) -> None:
    """Import each ``--gym-module`` so that the envs it registers exist."""
    for m in modules:
        try:
            importlib.import_module(m)
        except ImportError as e:
            raise EnvError(f"--gym-module {m}: cannot import it: {e}") from None


def make(name: str):
    """``gymnasium.make`` the env for ``name``, with its spaces checked; returns ``(env, obs_dim, n_actions)``."""
    import gymnasium
    from gymnasium import spaces

    gid = gym_id(name)
    try:
        env = gymnasium.make(gid)
    except gymnasium.error.Error as e:
        raise EnvError(f"{name}: Gymnasium cannot make {gid!r}: {e}") from None
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
        env.close()
        raise EnvError(f"{name}: observation space {obs_space} is not a 1-D Box")
    if not isinstance(act_space, spaces.Discrete):
        env.close()
        raise EnvError(f"{name}: action space {act_space} is not Discrete")
    if int(act_space.start) != 0:
        env.close()
        raise EnvError(f"{name}: Discrete actions start at {act_space.start}, not 0")
    obs_dim = int(obs_space.shape[0])
    if obs_dim > OBS_MAX:
        env.close()
        raise EnvError(
            f"{name} gives {obs_dim} observations; a protocol::Transition carries at most {OBS_MAX} (OBS_MAX)"
        )
    return env, obs_dim, int(act_space.n)


def describe(name: str) -> dict:
    """What ``python -m rl_actor describe`` prints for ``name``."""
    env, obs_dim, n_actions = make(name)
    max_steps = env.spec.max_episode_steps if env.spec is not None else None
    env.close()
    shown = name if name.startswith("gym:") or name in BUILTIN else f"gym:{name}"
    return {"env": shown, "gym_id": gym_id(name), "obs_dim": obs_dim, "n_actions": n_actions, "max_episode_steps": max_steps}


def env_seed(run_seed: int, actor: int, env: int) -> int:
    """The first reset's seed of environment ``env`` of actor ``actor`` (see the module doc)."""
    return int(np.random.SeedSequence([run_seed & 0xFFFFFFFFFFFFFFFF, actor, env]).generate_state(1)[0])


def check_obs(name: str, obs, obs_dim: int, step: int, what: str = "observation") -> np.ndarray:
    """``obs`` as float32 of shape ``(obs_dim,)`` with finite values, else an :class:`EnvError`."""
    a = np.asarray(obs, dtype=np.float32)
    if a.shape != (obs_dim,):
        raise EnvError(f"{name} returned an {what} of shape {a.shape} at step {step}, the run spec says ({obs_dim},)")
    if not np.isfinite(a).all():
        raise EnvError(f"{name} returned a non-finite {what} {a.tolist()} at step {step}")
    return a


class EnvSet:
    """The K environments of one actor, stepped one after another with auto-reset."""

    def __init__(self, name: str, k: int, obs_dim: int, n_actions: int, run_seed: int, actor: int):
        self.name = name
        self.envs = []
        for e in range(k):
            env, got_obs, got_actions = make(name)
            if (got_obs, got_actions) != (obs_dim, n_actions):
                env.close()
                self.close()
                raise EnvError(
                    f"{name} gives {got_obs} observations and {got_actions} actions, "
                    f"the run spec says {obs_dim} and {n_actions}"
                )
            self.envs.append(env)
        self.obs_dim = obs_dim
        self.steps = np.zeros(k, dtype=np.int64)  # steps taken by each env, for error messages
        self.obs = np.zeros((k, obs_dim), dtype=np.float32)
        for e, env in enumerate(self.envs):
            o, _ = env.reset(seed=env_seed(run_seed, actor, e))
            self.obs[e] = check_obs(self._label(e), o, obs_dim, 0, "reset observation")

    def _label(self, e: int) -> str:
        return f"{self.name} (environment {e})"

    def step(self, actions: np.ndarray, next_obs: np.ndarray, rewards: np.ndarray, flags: np.ndarray) -> None:
        """Step every env with its action; fill ``next_obs`` (the final observation
        for an env that ended), ``rewards`` and ``flags`` (bit 0 terminated, bit 1
        truncated); reset the ended ones, so ``self.obs`` is what to act on next."""
        for e, env in enumerate(self.envs):
            o, r, terminated, truncated, _ = env.step(int(actions[e]))
            self.steps[e] += 1
            step = int(self.steps[e])
            next_obs[e] = check_obs(self._label(e), o, self.obs_dim, step)
            r = float(r)
            if not np.isfinite(r):
                raise EnvError(f"{self._label(e)} returned a non-finite reward {r} at step {step}")
            rewards[e] = r
            flags[e] = (1 if terminated else 0) | (2 if truncated else 0)
            if terminated or truncated:
                o, _ = env.reset()
                self.obs[e] = check_obs(self._label(e), o, self.obs_dim, step, "reset observation")
            else:
                self.obs[e] = next_obs[e]

    def close(self) -> None:
        for env in self.envs:
            env.close()
