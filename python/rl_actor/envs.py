"""Which Gymnasium environment to step for a run spec's env name, and the
checks on what it gives back.

Names: ``gym:<Id>`` is ``gymnasium.make("<Id>")``; the built-in spellings map
to their Gymnasium twins (``acrobot-v1`` → ``Acrobot-v1``, ``mountaincar-v0``
→ ``MountainCar-v0``, ``cartpole-v1`` → ``CartPole-v1``). ``--gym-module M`` imports ``M`` first, so an env a
user's module registers exists.

Actions reach the learner as one index ``0..n`` (``n`` at most
``ACTIONS_MAX``). A ``Discrete`` space starting at 0 is taken as it is; any
other is played through a table of its actions, index ``a`` its row ``a``:
a ``Discrete(n, start=s)`` gives ``s + a``; a ``MultiDiscrete`` or
``MultiBinary`` is one joint index over all its parts (their product, the last
part changing fastest, as ``numpy.unravel_index`` counts); a continuous
``Box`` needs the name's option ``action-bins=K`` (``gym:Pendulum-v1,action-bins=5``)
and plays K evenly spaced values from ``low`` to ``high`` of each of its d
values, K^d actions in the same joint order. Its bounds must be finite.
A ``Tuple`` or ``Dict`` of these is one joint index over its parts (each
played as above, ``action-bins=K`` binning every ``Box`` in it; a ``Dict``'s
parts in its key order), its action a tuple or dict. The spaces of no fixed
length are refused as actions.

A name's options follow its id, each after a comma: ``action-bins=K``,
refused where it does nothing (a space that is not a ``Box``), and
``KEY=VALUE``, a keyword argument of ``gymnasium.make``
(``gym:FrozenLake-v1,is_slippery=false,map_name=8x8``), its value read as
JSON (``true``, ``3``, ``0.5``, ``null``, ``"4"``) or else taken as text. An
argument the env does not take is Gymnasium's error, named.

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
environment's index and the step; so is an exception the env raises in a
reset or a step. ``describe`` resets the env and steps it once, so that one
its options break fails before a run starts. :meth:`EnvSet.step` checks the K results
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

import functools
import itertools
import importlib
import json
import math

import numpy as np

from .spec import ACTIONS_MAX, OBS_MAX

BUILTIN = {"acrobot-v1": "Acrobot-v1", "mountaincar-v0": "MountainCar-v0", "cartpole-v1": "CartPole-v1"}


class EnvError(RuntimeError):
    """An environment that cannot be made, has the wrong spaces, or returned a bad value."""


def gym_id(name: str) -> str:
    """The Gymnasium id for a run spec's env name (its options left out)."""
    return split_name(name)[0]


def split_name(name: str) -> tuple[str, int | None, dict]:
    """A run spec's env name as its Gymnasium id, its ``action-bins`` option (``None`` if not given) and the
    keyword arguments its other options give ``gymnasium.make`` (see the module doc)."""
    if name.startswith("gym:"):
        gid, *options = name[len("gym:") :].split(",")
        if not gid:
            raise EnvError(f"{name!r}: no Gymnasium id after 'gym:'")
    elif name in BUILTIN:
        return BUILTIN[name], None, {}
    else:
        raise EnvError(f"unknown environment {name!r}: use gym:<Id> or one of {', '.join(BUILTIN)}")
    bins, kwargs = None, {}
    for option in options:
        key, eq, value = option.partition("=")
        if not eq or not (key == "action-bins" or key.isidentifier()):
            raise EnvError(
                f"{name}: option {option!r} is not action-bins=K or KEY=VALUE (a keyword argument of the env)"
            )
        if key == "action-bins":
            if bins is not None:
                raise EnvError(f"{name}: action-bins is given twice")
            if not (value.isascii() and value.isdigit()) or int(value) < 2:
                raise EnvError(f"{name}: action-bins={value}: expected a whole number of at least 2")
            bins = int(value)
        elif key in kwargs:
            raise EnvError(f"{name}: {key} is given twice")
        else:
            try:
                kwargs[key] = option_value(value)
            except ValueError as e:
                raise EnvError(f"{name}: {key}={value}: {e}") from None
    return gid, bins, kwargs


def option_value(text: str):
    """An option's value: what it reads as in JSON (``true``, ``3``, ``0.5``, ``null``, ``"4"``, ``[1, 2]``), or
    else the text itself (``8x8``); a ``ValueError`` for text that starts as a JSON string, list or object does
    (``[1``) but is not one."""
    try:
        return json.loads(text)
    except ValueError as e:
        if text[:1] in ('"', "[", "{"):
            raise ValueError(f"not JSON: {e}") from None
        return text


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

    gid, bins, kwargs = split_name(name)
    try:
        env = gymnasium.make(gid, **kwargs)
    except gymnasium.error.Error as e:
        raise EnvError(f"{name}: Gymnasium cannot make {gid!r}: {e}") from None
    except TypeError as e:
        if not kwargs:
            raise
        # An argument the env does not take ("got an unexpected keyword argument"), or of the wrong type.
        raise EnvError(f"{name}: Gymnasium cannot make {gid!r} with {kwargs}: {e}") from None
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
    obs_dim = int(obs_space.shape[0])
    if obs_dim > OBS_MAX:
        env.close()
        raise EnvError(f"{name} gives {obs_dim} observations; a transition carries at most {OBS_MAX} (OBS_MAX)")
    try:
        played = action_table(name, act_space, bins)
    except EnvError:
        env.close()
        raise
    if played is None:
        return env, obs_dim, int(act_space.n)
    table, how = played
    return joint_action(env, table, how), obs_dim, len(table)


def action_table(name: str, space, bins: int | None):
    """The env's actions for indices ``0..n`` (see the module doc) and how they are played in words (``as 5
    values per dimension``), or ``None`` for a ``Discrete`` space from 0, which is played as it is; an
    :class:`EnvError` for a space that cannot be. The actions are the rows of one array, or for a ``Tuple`` or
    ``Dict`` a list of tuples or dicts of such rows."""
    from gymnasium import spaces

    if bins is not None and not _has_box(space):
        raise EnvError(f"{name}: action-bins does nothing: the action space {space} is not a continuous Box")
    if isinstance(space, spaces.Discrete) and int(space.start) == 0:
        check_actions(name, space, int(space.n))
        return None
    table = _actions(name, space, bins)
    check_actions(name, space, len(table))
    if isinstance(space, spaces.Discrete):
        how = f"shifted by {int(space.start)}"
    elif isinstance(space, spaces.Box):
        how = f"as {bins} values per dimension"
    else:
        how = "as one joint index" + (f", a Box as {bins} values per dimension" if bins is not None else "")
    return table, how


def _has_box(space) -> bool:
    """Whether ``space`` is, or holds, a ``Box``."""
    from gymnasium import spaces

    if isinstance(space, spaces.Dict):
        return any(_has_box(s) for s in space.spaces.values())
    if isinstance(space, spaces.Tuple):
        return any(_has_box(s) for s in space.spaces)
    return isinstance(space, spaces.Box)


def _actions(name: str, space, bins: int | None):
    """The actions of ``space`` in index order: an array whose rows they are, or for a ``Tuple`` or ``Dict`` a
    list of tuples or dicts, one joint index over its parts (the last changing fastest). A space of more than
    ``ACTIONS_MAX`` actions is refused before its table is made. Every array is read-only (:func:`_read_only`)."""
    from gymnasium import spaces

    if isinstance(space, (spaces.Tuple, spaces.Dict)):
        keys = list(space.spaces) if isinstance(space, spaces.Dict) else None
        subspaces = list(space.spaces.values()) if keys is not None else list(space.spaces)
        if not subspaces:
            raise EnvError(f"{name}: action space {space} has no parts")
        parts = [_actions(name, s, bins) for s in subspaces]
        check_actions(name, space, math.prod(len(p) for p in parts))
        joint = itertools.product(*parts)  # the last part changes fastest, as unravel_index counts
        return [dict(zip(keys, row)) for row in joint] if keys is not None else [tuple(row) for row in joint]
    if isinstance(space, spaces.Discrete):
        n, start = int(space.n), int(space.start)
        check_actions(name, space, n)
        return _read_only((start + np.arange(n)).astype(space.dtype))
    if isinstance(space, spaces.MultiDiscrete):
        parts, start, dtype = space.nvec, space.start, space.dtype
    elif isinstance(space, spaces.MultiBinary):
        parts, start, dtype = np.full(space.shape, 2), np.zeros(space.shape, np.int64), space.dtype
    elif isinstance(space, spaces.Box):
        if not np.issubdtype(space.dtype, np.floating):
            raise EnvError(f"{name}: action space {space} is a Box of {space.dtype} values (only a float Box is binned)")
        if bins is None:
            raise EnvError(
                f"{name}: action space {space} is continuous: give its name the option action-bins=K "
                f"({name},action-bins=5) to play K evenly spaced values of each of its "
                f"{math.prod(space.shape)} dimensions"
            )
        if not space.is_bounded("both"):
            raise EnvError(f"{name}: action space {space} has an unbounded side: action-bins needs finite bounds")
        parts, start, dtype = np.full(space.shape, bins), None, space.dtype
    else:
        raise EnvError(
            f"{name}: action space {space} cannot be played as one index (Discrete, MultiDiscrete, MultiBinary, a "
            "continuous Box with action-bins=K, and Tuples and Dicts of these can)"
        )
    n = math.prod(int(p) for p in parts.flat)
    check_actions(name, space, n)
    digits = np.stack(np.unravel_index(np.arange(n), tuple(int(p) for p in parts.flat)), axis=1)  # (n, d)
    if isinstance(space, spaces.Box):
        low, high = (np.asarray(b, np.float64).reshape(-1) for b in (space.low, space.high))
        grid = np.linspace(low, high, bins)  # (K, d), in float64 (from float32 bounds numpy would count in float32)
        values = grid[digits, np.arange(digits.shape[1])]
    else:
        values = digits + np.asarray(start).reshape(-1)
    return _read_only(values.astype(dtype).reshape((n, *space.shape)))


def _read_only(table: np.ndarray) -> np.ndarray:
    """``table``, read-only: so are its rows, the actions an env is given (an env that writes to its action is
    an error, not a changed table)."""
    table.flags.writeable = False
    return table


def check_actions(name: str, space, n: int) -> None:
    """An :class:`EnvError` unless ``n`` (the actions ``space`` is played as) is 1 to ``ACTIONS_MAX``."""
    if not 1 <= n <= ACTIONS_MAX:
        raise EnvError(f"{name}: action space {space} is {n} actions; a run may have 1 to {ACTIONS_MAX} (ACTIONS_MAX)")


@functools.cache
def _joint_action_type():
    """The wrapper type of :func:`joint_action` (made on first use: gymnasium is imported only when an env is)."""
    import gymnasium
    from gymnasium import spaces

    class JointAction(gymnasium.ActionWrapper):
        """Plays index ``a`` of a ``Discrete(len(table))`` as the env's action ``table[a]``."""

        def __init__(self, env, table, how: str):
            super().__init__(env)
            self.table = table
            self.rows = list(table)  # made once: a step looks its action up, allocating nothing
            self.how = how  # how the index is played, for describe: "as 5 values per dimension"
            self.action_space = spaces.Discrete(len(table))

        def action(self, action):
            return self.rows[action]

    return JointAction


def joint_action(env, table, how: str):
    """``env`` with its actions played by index through ``table`` (see :func:`action_table`); ``how`` says so in
    words."""
    return _joint_action_type()(env, table, how)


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
    """What ``python -m rl_actor describe`` prints for ``name``: its sizes, its time limit, and how its spaces are
    played where they are not taken as they are (``observations``: the space flattened; ``actions``: the space
    behind the index), else ``None``."""
    from gymnasium.wrappers import FlattenObservation

    env, obs_dim, n_actions = make(name)
    try:
        # One reset and one step, so that an env its options break (a value of the wrong type) fails here, once,
        # and not in every actor after the run has started.
        for what, call in (("a reset", lambda: env.reset(seed=0)), ("a step with action 0", lambda: env.step(0))):
            try:
                call()
            except Exception as e:  # noqa: BLE001 - whatever the env raises is named, not a traceback
                raise EnvError(f"{name}: {what} raised {type(e).__name__}: {e}") from None
    except EnvError:
        env.close()
        raise
    max_steps = env.spec.max_episode_steps if env.spec is not None else None
    actions = f"{env.env.action_space} {env.how}" if isinstance(env, _joint_action_type()) else None
    inner = env.env if actions is not None else env
    observations = f"{inner.env.observation_space} flattened" if isinstance(inner, FlattenObservation) else None
    env.close()
    shown = name if name.startswith("gym:") or name in BUILTIN else f"gym:{name}"
    return {"env": shown, "gym_id": gym_id(name), "obs_dim": obs_dim, "n_actions": n_actions,
            "max_episode_steps": max_steps, "observations": observations, "actions": actions}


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
        for e in range(k):
            o = self._reset(e, env_seed(run_seed, actor, e))
            self.obs[e] = check_obs(self._label(e), o, obs_dim, 0, "reset observation")
        # What one step collects before checking it as a whole.
        self._step_fns = [env.step for env in self.envs]
        self._got_obs: list = [None] * k
        self._got_rewards: list = [0.0] * k
        self._got_flags: list[int] = [0] * k

    def _label(self, e: int) -> str:
        return f"{self.name} (environment {e})"

    def _raised(self, e: int, what: str, exc: Exception) -> EnvError:
        return EnvError(f"{self._label(e)}: {what} raised {type(exc).__name__}: {exc} at step {self.steps}")

    def _reset(self, e: int, seed: int | None = None):
        """The observation of env ``e``'s reset; an :class:`EnvError` for whatever the env raises."""
        try:
            o, _ = self.envs[e].reset(seed=seed)
        except Exception as exc:  # noqa: BLE001 - named, not a traceback
            raise self._raised(e, "its reset", exc) from None
        return o

    def step(self, actions: np.ndarray, next_obs: np.ndarray, rewards: np.ndarray, flags: np.ndarray) -> list[int]:
        """Step every env with its action; fill ``next_obs`` (the final observation
        for an env that ended), ``rewards`` and ``flags`` (bit 0 terminated, bit 1
        truncated); reset the ended ones, so ``self.obs`` is what to act on next.
        Returns the indices of the envs that ended, in order."""
        self.steps += 1
        got_obs, got_rewards, got_flags = self._got_obs, self._got_rewards, self._got_flags
        ended = []
        for e, (step, a) in enumerate(zip(self._step_fns, actions.astype(np.int64))):
            try:
                o, r, terminated, truncated, _ = step(a)
            except Exception as exc:  # noqa: BLE001 - named, not a traceback (a try costs nothing until it raises)
                raise self._raised(e, f"its step with action {int(a)}", exc) from None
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
            o = self._reset(e)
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
