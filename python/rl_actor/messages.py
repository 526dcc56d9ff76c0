"""The run's messages besides the spec, as ctypes structures under the
iceoryx2 type names, sizes and offsets of ``protocol/README.md``.

``transition_dtype(d)`` is a numpy structured dtype that mirrors one
transition of a run with ``d`` observation values byte for byte (a 32-byte
header, then ``obs`` and ``next_obs``), so a whole batch is written with numpy
and copied straight into a loaned ``[TransitionWord]`` slice (no ctypes
object per transition).
"""

from __future__ import annotations

import ctypes

import numpy as np

FLAG_TERMINATED = 1
FLAG_TRUNCATED = 2
COMMAND_STOP = 1
EVERY_ACTOR = 0xFFFF


class TransitionWord(ctypes.Structure):
    """``rl::TransitionWord``, 8 bytes, alignment 8: the element of a ``transitions/I`` slice.

    A batch of ``n`` transitions of a run with ``obs_dim`` = d is a slice of
    ``n * stride_words(d)`` words, each transition laid out as
    :func:`transition_dtype` says.
    """

    _fields_ = [("bits", ctypes.c_uint64)]

    @staticmethod
    def type_name() -> str:
        return "rl::TransitionWord"


#: Words of a transition's header (32 bytes).
HEADER_WORDS = 4


def stride_words(d: int) -> int:
    """Words of one transition with ``d`` observation values: ``4 + d`` (``32 + 8·d`` bytes)."""
    return HEADER_WORDS + d


def transition_dtype(d: int) -> np.dtype:
    """One transition of a run with ``obs_dim`` = ``d`` as a numpy record, byte for byte the wire's.

    The bytes 27..32 are padding: they stay as the array was made (``np.zeros``: zero).
    """
    return np.dtype(
        {
            "names": ["weights_version", "reward", "behaviour_prob", "action", "actor", "env", "obs_len", "flags",
                      "obs", "next_obs"],
            "formats": ["<u8", "<f4", "<f4", "<u4", "<u2", "<u2", "<u2", "u1", ("<f4", (d,)), ("<f4", (d,))],
            "offsets": [0, 8, 12, 16, 20, 22, 24, 26, 32, 32 + 4 * d],
            "itemsize": 8 * stride_words(d),
        }
    )


class EpisodeResult(ctypes.Structure):
    """``rl::EpisodeResult``, 24 bytes, alignment 8."""

    _fields_ = [
        ("ret", ctypes.c_double),
        ("weights_version", ctypes.c_uint64),
        ("length", ctypes.c_uint32),
        ("actor", ctypes.c_uint16),
        ("env", ctypes.c_uint16),
    ]

    @staticmethod
    def type_name() -> str:
        return "rl::EpisodeResult"


class WeightsHeader(ctypes.Structure):
    """``rl::WeightsHeader``, 48 bytes, alignment 8: the user header of the ``[f32]`` weights."""

    _fields_ = [
        ("version", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("published_ns", ctypes.c_uint64),
        ("layout_hash", ctypes.c_uint64),
        ("n_params", ctypes.c_uint32),
        ("epsilon", ctypes.c_float),
        ("tau", ctypes.c_float),
        ("algo", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
    ]

    @staticmethod
    def type_name() -> str:
        return "rl::WeightsHeader"


class Credit(ctypes.Structure):
    """``rl::Credit``, 24 bytes, alignment 8."""

    _fields_ = [
        ("allowance", ctypes.c_uint64),
        ("min_sequence", ctypes.c_uint64),
        ("consumed", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "rl::Credit"


class Status(ctypes.Structure):
    """``rl::Status``, 64 bytes, alignment 8."""

    _fields_ = [
        ("elapsed_s", ctypes.c_double),
        ("episodes", ctypes.c_uint64),
        ("env_steps", ctypes.c_uint64),
        ("updates", ctypes.c_uint64),
        ("ema", ctypes.c_double),
        ("mean100", ctypes.c_double),
        ("rejected", ctypes.c_uint64),
        ("lag_avg", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "rl::Status"


class Control(ctypes.Structure):
    """``rl::Control``, 16 bytes, alignment 8."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("command", ctypes.c_uint32),
        ("actor", ctypes.c_uint16),
        ("_pad", ctypes.c_uint8 * 2),
    ]

    @staticmethod
    def type_name() -> str:
        return "rl::Control"


SIZES = {TransitionWord: 8, EpisodeResult: 24, WeightsHeader: 48, Credit: 24, Status: 64, Control: 16}
for _cls, _size in SIZES.items():
    assert ctypes.sizeof(_cls) == _size, (_cls.__name__, ctypes.sizeof(_cls))
    assert ctypes.alignment(_cls) == 8, _cls.__name__
assert transition_dtype(6).itemsize == 80
