"""The run spec (``rl::RunSpec``): its ctypes layout, decoding and validation.

Everything an actor needs to act that is not in the weights, as
``protocol/README.md`` ("RunSpec") lays it out; ``RunSpec.validate`` performs
the receiver's checks listed there and ``layout_hash`` is the README's FNV-1a
encoding of the layer sizes and bias flag.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

VERSION = 3
#: The most observation values a run's transitions may carry (``protocol::OBS_MAX``).
OBS_MAX = 1024
#: The most actions a run may have (``protocol::ACTIONS_MAX``).
ACTIONS_MAX = 256
MAX_SIZES = 15
#: The largest ε-ladder α a spec may carry (``protocol::spec::LADDER_MAX``).
LADDER_MAX = 100.0

ALGOS = {1: "q", 2: "sarsa", 3: "dqn", 4: "dqn-sarsa", 5: "reinforce", 6: "mc-a2c", 7: "td-a2c", 8: "a2c", 9: "ppo", 10: "td-lambda-a2c"}
POLICY_EPSILON_GREEDY = 1
POLICY_SOFTMAX = 2
ACTIVATION_RELU, ACTIVATION_TANH = 1, 2
HEAD_Q, HEAD_LOGITS, HEAD_LOGITS_V = 1, 2, 3


class SpecError(ValueError):
    """A run spec that fails the README's checks."""


class RawRunSpec(ctypes.Structure):
    """``rl::RunSpec``, 176 bytes, alignment 8."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("algo", ctypes.c_uint8),
        ("policy", ctypes.c_uint8),
        ("activation", ctypes.c_uint8),
        ("bias", ctypes.c_uint8),
        ("env", ctypes.c_uint8 * 64),
        ("obs_dim", ctypes.c_uint32),
        ("n_actions", ctypes.c_uint32),
        ("n_sizes", ctypes.c_uint8),
        ("head", ctypes.c_uint8),
        ("actors", ctypes.c_uint16),
        ("envs_per_actor", ctypes.c_uint32),
        ("sizes", ctypes.c_uint32 * MAX_SIZES),
        ("epsilon_ladder", ctypes.c_float),
        ("batch", ctypes.c_uint32),
        ("n_params", ctypes.c_uint32),
        ("seed", ctypes.c_uint64),
        ("layout_hash", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "rl::RunSpec"


assert ctypes.sizeof(RawRunSpec) == 176, ctypes.sizeof(RawRunSpec)
assert ctypes.alignment(RawRunSpec) == 8


def layout_hash(sizes: list[int], bias: bool) -> int:
    """FNV-1a 64 over u64 little-endian values: ``len(sizes)``, each size, the bias flag."""
    h = 0xCBF29CE484222325
    for v in [len(sizes), *sizes, int(bias)]:
        for b in int(v).to_bytes(8, "little"):
            h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def n_params(sizes: list[int], bias: bool) -> int:
    """Parameters of the MLP: ``in·out (+ out)`` per layer."""
    return sum(i * o + (o if bias else 0) for i, o in zip(sizes, sizes[1:]))


@dataclass(frozen=True)
class RunSpec:
    """A decoded, validated run spec."""

    algo: int
    policy: int
    activation: int
    epsilon_ladder: float
    bias: bool
    env: str
    obs_dim: int
    n_actions: int
    head: int
    actors: int
    envs_per_actor: int
    sizes: tuple[int, ...]
    batch: int
    n_params: int
    seed: int
    layout_hash: int

    @property
    def algo_name(self) -> str:
        return ALGOS[self.algo]

    def epsilon_exponents(self, actor: int) -> "list[float]":
        """Per environment of actor ``actor``, the power of the broadcast ε it acts with: Ape-X's ladder
        ``1 + α·i/(N − 1)`` over the run's ``N = actors × envs_per_actor`` streams (``i = actor·envs_per_actor
        + env``), as ``RunSpec::stream_epsilon_exponent``; all 1 without a ladder or with one stream."""
        k, n = self.envs_per_actor, self.actors * self.envs_per_actor
        if self.epsilon_ladder == 0.0 or n < 2:
            return [1.0] * k
        # float32, as the Rust actor computes it
        a, d = np.float32(self.epsilon_ladder), np.float32(n - 1)
        return [float(np.float32(1.0) + a * np.float32(actor * k + e) / d) for e in range(k)]

    @staticmethod
    def decode(raw: RawRunSpec) -> "RunSpec":
        """Check ``raw`` as ``RunSpec::validate`` does; raise :class:`SpecError` naming the fault."""
        if raw.version != VERSION:
            raise SpecError(f"run spec version {raw.version}, this actor speaks version {VERSION}")
        if raw.algo not in ALGOS:
            raise SpecError(f"run spec names unknown algorithm code {raw.algo}")
        if raw.policy not in (POLICY_EPSILON_GREEDY, POLICY_SOFTMAX):
            raise SpecError(f"run spec names unknown policy code {raw.policy}")
        if raw.activation not in (ACTIVATION_RELU, ACTIVATION_TANH):
            raise SpecError(f"run spec names unknown activation code {raw.activation}")
        ladder = float(raw.epsilon_ladder)
        if not 0.0 <= ladder <= LADDER_MAX or (ladder > 0.0 and raw.policy != POLICY_EPSILON_GREEDY):
            raise SpecError(f"run spec epsilon_ladder {ladder} is not in [0, {LADDER_MAX:g}], or is given with a softmax policy")
        if raw.bias not in (0, 1):
            raise SpecError(f"run spec bias flag {raw.bias} (must be 0 or 1)")
        if raw.head not in (HEAD_Q, HEAD_LOGITS, HEAD_LOGITS_V):
            raise SpecError(f"run spec names unknown head code {raw.head}")
        name_bytes = bytes(raw.env)
        nul = name_bytes.find(0)
        if nul <= 0 or any(name_bytes[nul:]):
            raise SpecError("run spec env name is empty, not NUL-terminated or not NUL-padded")
        try:
            env = name_bytes[:nul].decode("utf-8")
        except UnicodeDecodeError as e:
            raise SpecError(f"run spec env name is not UTF-8: {e}") from None
        if not 2 <= raw.n_sizes <= MAX_SIZES:
            raise SpecError(f"run spec n_sizes {raw.n_sizes}, must be 2..={MAX_SIZES}")
        sizes = tuple(int(s) for s in raw.sizes[: raw.n_sizes])
        if any(s == 0 for s in sizes):
            raise SpecError(f"run spec has a layer of size 0: {list(sizes)}")
        if sizes[0] != raw.obs_dim:
            raise SpecError(f"run spec sizes[0] = {sizes[0]} but obs_dim = {raw.obs_dim}")
        outputs = raw.n_actions + (1 if raw.head == HEAD_LOGITS_V else 0)
        if sizes[-1] != outputs:
            raise SpecError(f"run spec last size {sizes[-1]}, head {raw.head} with {raw.n_actions} actions needs {outputs}")
        for field in ("actors", "envs_per_actor", "batch"):
            if getattr(raw, field) < 1:
                raise SpecError(f"run spec {field} is 0")
        bias = raw.bias == 1
        want_hash = layout_hash(list(sizes), bias)
        if raw.layout_hash != want_hash:
            raise SpecError(f"run spec layout_hash {raw.layout_hash:#x}, its sizes and bias hash to {want_hash:#x}")
        want_params = n_params(list(sizes), bias)
        if raw.n_params != want_params:
            raise SpecError(f"run spec n_params {raw.n_params}, its sizes give {want_params}")
        if raw.obs_dim > OBS_MAX:
            raise SpecError(f"run spec obs_dim {raw.obs_dim} exceeds the {OBS_MAX} values a transition carries")
        if raw.n_actions > ACTIONS_MAX:
            raise SpecError(f"run spec n_actions {raw.n_actions} exceeds the {ACTIONS_MAX} actions a run may have")
        return RunSpec(
            algo=raw.algo,
            policy=raw.policy,
            activation=raw.activation,
            epsilon_ladder=ladder,
            bias=bias,
            env=env,
            obs_dim=raw.obs_dim,
            n_actions=raw.n_actions,
            head=raw.head,
            actors=raw.actors,
            envs_per_actor=raw.envs_per_actor,
            sizes=sizes,
            batch=raw.batch,
            n_params=raw.n_params,
            seed=raw.seed,
            layout_hash=raw.layout_hash,
        )
