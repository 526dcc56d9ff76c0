"""Test environments registered with Gymnasium: one with 1025 observations (one more than a transition carries),
one that returns NaN at step 3, and ``Faulty-v0``, whose instances (numbered in the order they are made) return
what ``Faulty.plan`` says."""

import gymnasium
import numpy as np
from gymnasium import spaces


class Wide(gymnasium.Env):
    observation_space = spaces.Box(-1.0, 1.0, shape=(1025,), dtype=np.float32)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1025, np.float32), {}

    def step(self, action):
        return np.zeros(1025, np.float32), 0.0, False, False, {}


class Counting(gymnasium.Env):
    """Counts the steps of its episode in ``self.t``; a reset observes zeros. A subclass sets its
    ``observation_space`` and gives each step's observation and reward in ``_at(t)``."""

    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action):
        self.t += 1
        obs, reward = self._at(self.t)
        return obs, reward, False, False, {}


class NaNAt3(Counting):
    observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)

    def _at(self, t):
        v = np.float32("nan") if t == 3 else np.float32(t)
        return np.array([v, 0.0], np.float32), -1.0


class Faulty(gymnasium.Env):
    """Observations ``[instance, t]``, reward ``-1``, terminated at step ``Faulty.end`` (if set); instance ``i``
    returns ``value`` in place of ``what`` (``"obs"``, ``"reward"`` or ``"reset"``) at step ``t`` for each
    ``Faulty.plan[i] = (t, what, value)``. Every action it is given is kept in ``Faulty.actions``."""

    observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
    action_space = spaces.Discrete(2)
    plan: dict = {}
    end: int | None = None
    made = 0
    actions: list = []

    @classmethod
    def start(cls, plan: dict, end: int | None = None) -> None:
        cls.plan, cls.end, cls.made, cls.actions = plan, end, 0, []

    def __init__(self):
        self.i = Faulty.made
        Faulty.made += 1
        self.t = 0  # steps of this instance, over all its episodes
        self.ep = 0  # steps of its episode

    def _fault(self, what: str, normal):
        t, w, value = Faulty.plan.get(self.i, (None, None, None))
        return value if (t, w) == (self.t, what) else normal

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.ep = 0
        return self._fault("reset", np.array([self.i, 0.0], np.float32)), {}

    def step(self, action):
        Faulty.actions.append(action)
        self.t += 1
        self.ep += 1
        obs = self._fault("obs", np.array([self.i, self.t], np.float32))
        return obs, self._fault("reward", -1.0), Faulty.end is not None and self.ep == Faulty.end, False, {}


gymnasium.register("Faulty-v0", entry_point=Faulty, disable_env_checker=True)
gymnasium.register("Wide-v0", entry_point=Wide)
gymnasium.register("NaNAt3-v0", entry_point=NaNAt3, disable_env_checker=True)


class Mixed(gymnasium.Env):
    """A ``Dict`` observation of a 2×3 ``Box``, a ``Discrete(3, start=1)`` and a ``MultiBinary(2)``: flattened
    to 2 + 3 + 6 = 11 values (the keys in sorted order: bits, cell, pos)."""

    observation_space = spaces.Dict(
        {"pos": spaces.Box(-1.0, 1.0, shape=(2, 3), dtype=np.float32), "cell": spaces.Discrete(3, start=1),
         "bits": spaces.MultiBinary(2)}
    )
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action):
        return self._obs(), 0.0, True, False, {}

    @staticmethod
    def _obs():
        pos = np.arange(6, dtype=np.float32).reshape(2, 3) / 10
        return {"pos": pos, "cell": 2, "bits": np.array([1, 0], dtype=np.int8)}


class Unsized(gymnasium.Env):
    """A ``Sequence`` observation: no fixed length."""

    observation_space = spaces.Sequence(spaces.Discrete(3))
    action_space = spaces.Discrete(2)


gymnasium.register("Mixed-v0", entry_point=Mixed, max_episode_steps=10)
gymnasium.register("Unsized-v0", entry_point=Unsized)


class Acts(gymnasium.Env):
    """Observation ``[0]``; keeps every action it is given in ``Acts.got``. Each registered id below sets its
    ``action_space``."""

    observation_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    got: list = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        Acts.got.append(action)
        return np.zeros(1, np.float32), 0.0, False, False, {}


def _acts(space):
    return type("Acts", (Acts,), {"action_space": space})


for _id, _space in {
    "BoxActs-v0": spaces.Box(np.array([-1.0, 0.0], np.float32), np.array([1.0, 10.0], np.float32)),
    "UnboundedActs-v0": spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float32),
    "IntBoxActs-v0": spaces.Box(0, 3, shape=(1,), dtype=np.int64),
    "MultiActs-v0": spaces.MultiDiscrete([3, 2], start=[1, -1]),
    "BinaryActs-v0": spaces.MultiBinary(3),
    "StartActs-v0": spaces.Discrete(3, start=-1),
    "TupleActs-v0": spaces.Tuple((spaces.Discrete(2), spaces.Discrete(3, start=1))),
    "DictActs-v0": spaces.Dict({"torque": spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32), "move": spaces.Discrete(3)}),
    "SequenceActs-v0": spaces.Tuple((spaces.Discrete(2), spaces.Sequence(spaces.Discrete(2)))),
    "HugeTupleActs-v0": spaces.Tuple((spaces.Discrete(16), spaces.MultiBinary(4), spaces.Discrete(2))),
    "HugeActs-v0": spaces.MultiDiscrete([16, 17]),
}.items():
    gymnasium.register(_id, entry_point=_acts(_space), disable_env_checker=True)


class RaisesAt2(Counting):
    """Raises ``RuntimeError("boom")`` in its second step."""

    observation_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def _at(self, t):
        if t == 2:
            raise RuntimeError("boom")
        return np.zeros(1, np.float32), 0.0


gymnasium.register("RaisesAt2-v0", entry_point=RaisesAt2, disable_env_checker=True)
