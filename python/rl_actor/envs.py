"""Which Gymnasium environment to step for a run spec's env name, and the
checks on what it gives back.

Names: ``gym:<Id>`` is ``gymnasium.make("<Id>")``; the built-in spellings map
to their Gymnasium twins (``acrobot-v1`` → ``Acrobot-v1``, ``mountaincar-v0``
→ ``MountainCar-v0``, ``cartpole-v1`` → ``CartPole-v1``). ``--gym-module M`` imports ``M`` first, so an env a
user's module registers exists. The action space must be ``Discrete``.

Observations reach the learner as one flat float32 vector of at most
``OBS_MAX`` values. A 1-D ``Box`` is taken as it is; any other observation
space built of ``Box``, ``Discrete``, ``MultiDiscrete`` and ``MultiBinary``
(alone, or in ``Tuple`` and ``Dict`` spaces) is flattened by Gymnasium's
``FlattenObservation``, as Stable-Baselines3 preprocesses such spaces: a
``Discrete(n)`` becomes a one-hot vector of n values (FrozenLake's 16
states, 16 values), a ``MultiDiscrete`` one one-hot per part, a ``Tuple`` or
``Dict`` its parts one after another (Blackjack's ``Tuple(Discrete(32),
Discrete(11), Discrete(2))``, 45 values), a ``Box`` of any shape its values
in C order. ``Text``, ``Sequence``, ``Graph`` and ``OneOf`` spaces, which
have no fixed length, are refused.

Seeds: environment ``e`` of actor ``I`` in a run with seed ``S`` is reset
first with the seed ``numpy.random.SeedSequence([S, I, e]).generate_state(1)``
(one u32) and later without a seed, continuing its own generator. This is
this package's own derivation; it does not reproduce the Rust actor's
start states.

Every observation is checked (shape ``(obs_dim,)``, finite values), and so
is every reward: a fault is an :class:`EnvError` naming the env id, the
environment's index and the step. :meth:`EnvSet.step` checks the K results
of a step together — one conversion of the K observations to a ``(K,
obs_dim)`` float32 block, one ``isfinite`` over it, the same for the K
rewards — and only when that fails looks at each env in turn for the first
fault (observations first, then rewards, then the observations of the envs
it reset), so the message is as precise as a per-env check's.

Actions reach ``env.step`` as numpy ``int64`` scalars, the type of
Gymnasium's own ``Discrete.sample()``: ``Discrete.contains`` (which CartPole
asserts every step) checks those faster than Python ints.
"""

from __future__ import annotations

import importlib
import math

import numpy as np

from .spec import ACTIONS_MAX, OBS_MAX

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
        if not m:
            raise EnvError("--gym-module '': an empty module name")
        try:
            importlib.import_module(m)
        except Exception as e:  # noqa: BLE001 - whatever the user's module raises is named, not a traceback
            raise EnvError(f"--gym-module {m}: cannot import it: {type(e).__name__}: {e}") from None


def make(name: str):
    """``gymnasium.make`` the env for ``name``, with its spaces checked; returns ``(env, obs_dim, n_actions)``."""
    import gymnasium
    from gymnasium import spaces

    gid = gym_id(name)
    try:
        env = gymnasium.make(gid)
    except gymnasium.error.Error as e:
        raise EnvError(f"{name}: Gymnasium cannot make {gid!r}: {e}") from None
    except ImportError as e:
        # An id of the form "module:Env-v0" imports its module first.
        raise EnvError(f"{name}: Gymnasium cannot make {gid!r}: importing for it failed: {e}") from None
    obs_space, act_space = env.observation_space, env.action_space
    if not (isinstance(obs_space, spaces.Box) and len(obs_space.shape) == 1):
        if not flattens(obs_space):
            env.close()
            raise EnvError(
                f"{name}: observation space {obs_space} has no fixed length (a Box, Discrete, MultiDiscrete or "
                "MultiBinary, or a Tuple or Dict of them, is flattened to one vector; Text, Sequence, Graph and "
                "OneOf are not)"
            )
        from gymnasium.wrappers import FlattenObservation

        env = FlattenObservation(env)
        obs_space = env.observation_space
    if not isinstance(act_space, spaces.Discrete):
        env.close()
        raise EnvError(f"{name}: action space {act_space} is not Discrete")
    if int(act_space.start) != 0:
        env.close()
        raise EnvError(f"{name}: Discrete actions start at {act_space.start}, not 0")
    obs_dim = int(obs_space.shape[0])
    if obs_dim > OBS_MAX:
        env.close()
        raise EnvError(f"{name} gives {obs_dim} observations; a transition carries at most {OBS_MAX} (OBS_MAX)")
    if int(act_space.n) > ACTIONS_MAX:
        env.close()
        raise EnvError(f"{name} has {act_space.n} actions; a run may have at most {ACTIONS_MAX} (ACTIONS_MAX)")
    return env, obs_dim, int(act_space.n)


def flattens(space) -> bool:
    """Whether ``space`` flattens to a vector of fixed length (see the module doc)."""
    from gymnasium import spaces

    if isinstance(space, (spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary)):
        return True
    if isinstance(space, spaces.Tuple):
        return all(flattens(s) for s in space.spaces)
    if isinstance(space, spaces.Dict):
        return all(flattens(s) for s in space.spaces.values())
    return False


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
    try:
        a = np.asarray(obs, dtype=np.float32)
    except (TypeError, ValueError):
        raise EnvError(f"{name} returned an {what} {obs!r} that is not an array of numbers at step {step}") from None
    if a.shape != (obs_dim,):
        raise EnvError(f"{name} returned an {what} of shape {a.shape} at step {step}, the run spec says ({obs_dim},)")
    if not np.isfinite(a).all():
        raise EnvError(f"{name} returned a non-finite {what} {a.tolist()} at step {step}")
    return a


def check_reward(name: str, reward, step: int) -> float:
    """``reward`` as a finite float, else an :class:`EnvError`."""
    try:
        r = float(reward)
    except (TypeError, ValueError):
        raise EnvError(f"{name} returned a reward {reward!r} that is not a number at step {step}") from None
    if not math.isfinite(r):
        raise EnvError(f"{name} returned a non-finite reward {r} at step {step}")
    return r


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
        self.k = k
        self.obs_dim = obs_dim
        self.steps = 0  # steps taken by every env (they step together), for error messages
        self.obs = np.zeros((k, obs_dim), dtype=np.float32)
        for e, env in enumerate(self.envs):
            o, _ = env.reset(seed=env_seed(run_seed, actor, e))
            self.obs[e] = check_obs(self._label(e), o, obs_dim, 0, "reset observation")
        # What one step collects before checking it as a whole.
        self._step_fns = [env.step for env in self.envs]
        self._got_obs: list = [None] * k
        self._got_rewards: list = [0.0] * k
        self._got_flags: list[int] = [0] * k

    def _label(self, e: int) -> str:
        return f"{self.name} (environment {e})"

    def step(self, actions: np.ndarray, next_obs: np.ndarray, rewards: np.ndarray, flags: np.ndarray) -> list[int]:
        """Step every env with its action; fill ``next_obs`` (the final observation
        for an env that ended), ``rewards`` and ``flags`` (bit 0 terminated, bit 1
        truncated); reset the ended ones, so ``self.obs`` is what to act on next.
        Returns the indices of the envs that ended, in order."""
        self.steps += 1
        got_obs, got_rewards, got_flags = self._got_obs, self._got_rewards, self._got_flags
        ended = []
        for e, (step, a) in enumerate(zip(self._step_fns, actions.astype(np.int64))):
            o, r, terminated, truncated, _ = step(a)
            got_obs[e] = o
            got_rewards[e] = r
            if terminated or truncated:
                got_flags[e] = (1 if terminated else 0) | (2 if truncated else 0)
                ended.append(e)
            else:
                got_flags[e] = 0
        next_obs[...] = self._obs_block(got_obs, "observation")
        rewards[...] = self._reward_block(got_rewards)
        flags[...] = got_flags
        self.obs[...] = next_obs
        for e in ended:
            o, _ = self.envs[e].reset()
            self.obs[e] = check_obs(self._label(e), o, self.obs_dim, self.steps, "reset observation")
        return ended

    def _obs_block(self, got: list, what: str) -> np.ndarray:
        """The K observations as a checked ``(K, obs_dim)`` float32 block; an
        :class:`EnvError` for the first env whose observation is at fault."""
        try:
            block = np.array(got, dtype=np.float32)
        except (TypeError, ValueError):  # ragged, or not numbers: find out which env below
            block = None
        if block is not None and block.shape == (self.k, self.obs_dim) and np.isfinite(block).all():
            return block
        return np.stack([check_obs(self._label(e), o, self.obs_dim, self.steps, what) for e, o in enumerate(got)])

    def _reward_block(self, got: list) -> np.ndarray:
        """The K rewards as checked float64s; an :class:`EnvError` for the first env whose reward is at fault."""
        try:
            block = np.array(got, dtype=np.float64)
        except (TypeError, ValueError):
            block = None
        if block is not None and block.shape == (self.k,) and np.isfinite(block).all():
            return block
        return np.array([check_reward(self._label(e), r, self.steps) for e, r in enumerate(got)])

    def close(self) -> None:
        for env in self.envs:
            env.close()
