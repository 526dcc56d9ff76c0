"""The behaviour policies of ``protocol/README.md``, batched over K environments.

Each returns ``(actions, behaviour_prob)`` for the first ``n_actions``
network outputs of every row:

- ε-greedy: ``g = argmax x`` (lowest index among ties); with probability ε an
  action uniform over all ``n`` (possibly ``g``), else ``g``; the probability
  is ``1 − ε + ε/n`` for ``g`` and ``ε/n`` for any other action.
- softmax with temperature τ: ``π(a) ∝ exp((x_a − max x)/τ)``; ``a ~ π``;
  the probability is ``π(a)``.
- uniform (``--random``, a throughput probe with no network): every action
  with probability ``1/n``, drawn for many steps at once (one generator call
  per :data:`UNIFORM_BLOCK` steps, not one per step).
"""

from __future__ import annotations

import numpy as np


def epsilon_greedy(x: np.ndarray, epsilon, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """ε-greedy over rows of ``x`` (shape ``(K, n)``): ``epsilon`` one value, or one per row."""
    k, n = x.shape
    greedy = x.argmax(axis=1)  # the first maximum: the lowest index among ties
    explore = rng.random(k) < epsilon
    random_actions = rng.integers(0, n, size=k)
    actions = np.where(explore, random_actions, greedy)
    eps = np.asarray(epsilon, dtype=np.float32)
    other = eps / np.float32(n)  # float32 arithmetic throughout
    prob = np.where(actions == greedy, np.float32(1.0) - eps + other, other)
    return actions.astype(np.uint32), prob


def softmax_probs(x: np.ndarray, tau: float) -> np.ndarray:
    """π of every row: ``exp((x − max x)/τ)`` normalised, in float64."""
    z = (x.astype(np.float64) - x.max(axis=1, keepdims=True)) / float(tau)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def softmax(x: np.ndarray, tau: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Draw from the softmax with temperature τ over rows of ``x``."""
    pi = softmax_probs(x, tau)
    cdf = np.cumsum(pi, axis=1)
    u = rng.random((x.shape[0], 1)) * cdf[:, -1:]
    actions = np.minimum((u >= cdf).sum(axis=1), x.shape[1] - 1)
    prob = pi[np.arange(x.shape[0]), actions].astype(np.float32)
    return actions.astype(np.uint32), prob


#: Steps of actions :class:`Uniform` draws per generator call.
UNIFORM_BLOCK = 256


class Uniform:
    """Uniform random actions for K environments, ``UNIFORM_BLOCK`` steps drawn at a time."""

    def __init__(self, n: int, k: int, rng: np.random.Generator):
        self.n, self.k, self.rng = n, k, rng
        self.prob = np.full(k, 1.0 / n, dtype=np.float32)
        self._block = np.empty((0, k), dtype=np.uint32)
        self._next = 0

    def __call__(self) -> tuple[np.ndarray, np.ndarray]:
        """The next step's ``(actions, behaviour_prob)``: a row of the drawn block, and
        the same ``1/n`` array every call (read them, never write to them)."""
        if self._next == len(self._block):
            self._block = self.rng.integers(0, self.n, size=(UNIFORM_BLOCK, self.k), dtype=np.uint32)
            self._next = 0
        actions = self._block[self._next]
        self._next += 1
        return actions, self.prob
