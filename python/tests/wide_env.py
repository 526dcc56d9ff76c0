"""Test environments registered with Gymnasium: one with 1025 observations (one more than a transition carries),
one that returns NaN at step 3."""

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


class NaNAt3(gymnasium.Env):
    observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        v = np.float32("nan") if self.t == 3 else np.float32(self.t)
        return np.array([v, 0.0], np.float32), -1.0, False, False, {}


gymnasium.register("Wide-v0", entry_point=Wide)
gymnasium.register("NaNAt3-v0", entry_point=NaNAt3, disable_env_checker=True)
