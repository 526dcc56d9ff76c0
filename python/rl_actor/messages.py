"""The run's messages besides the spec, as ctypes structures under the
iceoryx2 type names, sizes and offsets of ``protocol/README.md``.

``TRANSITION_DTYPE`` is a numpy structured dtype that mirrors
``rl::Transition`` byte for byte, so a whole batch is written with numpy
straight into a loaned slice (no ctypes object per transition).
"""

from __future__ import annotations

import ctypes

import numpy as np

from .spec import OBS_MAX

FLAG_TERMINATED = 1
FLAG_TRUNCATED = 2
COMMAND_STOP = 1
EVERY_ACTOR = 0xFFFF


class Transition(ctypes.Structure):
    """``rl::Transition``, 80 bytes, alignment 8."""

    _fields_ = [
        ("weights_version", ctypes.c_uint64),
        ("obs", ctypes.c_float * OBS_MAX),
        ("next_obs", ctypes.c_float * OBS_MAX),
        ("reward", ctypes.c_float),
        ("behaviour_prob", ctypes.c_float),
        ("action", ctypes.c_uint32),
        ("actor", ctypes.c_uint16),
        ("env", ctypes.c_uint16),
        ("flags", ctypes.c_uint8),
        ("obs_len", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 6),
    ]

    @staticmethod
    def type_name() -> str:
        return "rl::Transition"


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


SIZES = {Transition: 80, EpisodeResult: 24, WeightsHeader: 48, Credit: 24, Status: 64, Control: 16}
for _cls, _size in SIZES.items():
    assert ctypes.sizeof(_cls) == _size, (_cls.__name__, ctypes.sizeof(_cls))
    assert ctypes.alignment(_cls) == 8, _cls.__name__

#: ``rl::Transition`` as a numpy record; its field offsets are ctypes' (checked below).
TRANSITION_DTYPE = np.dtype(
    {
        "names": [n for n, _ in Transition._fields_ if n != "_pad"],
        "formats": ["<u8", ("<f4", OBS_MAX), ("<f4", OBS_MAX), "<f4", "<f4", "<u4", "<u2", "<u2", "u1", "u1"],
        "offsets": [getattr(Transition, n).offset for n, _ in Transition._fields_ if n != "_pad"],
        "itemsize": ctypes.sizeof(Transition),
    }
)
assert TRANSITION_DTYPE.itemsize == 80
assert [TRANSITION_DTYPE.fields[n][1] for n in TRANSITION_DTYPE.names] == [0, 8, 32, 56, 60, 64, 68, 70, 72, 73]
