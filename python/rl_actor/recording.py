"""Recorded transitions: the ``.tdat`` file an actor writes with ``--record DIR``.

The format is the Rust actors' (``protocol::recording``; the byte layout is
in ``protocol/README.md``), so ``learner inspect`` and ``learner
--from-recording`` read a Python actor's recording as they read a Rust one's::

    preamble  8 B   "RLTDAT", format version u16 LE (= 2)
    header          length u32 LE, CRC32 u32 LE of the body, body = the header's fields (below)
    chunk*          "CHNK", length u32 LE, CRC32 u32 LE of the body,
                    body = n transitions, each its 32 + 8·d wire bytes, as published

The header body is bincode 2 with fixed-width integers: ``env`` (u64 length
and its UTF-8 bytes), ``obs_dim`` u16, ``n_actions`` u16, ``algo`` (as
``env``), ``seed`` u64, ``actor`` u16, ``created_unix_s`` u64.

Each published batch is appended as one chunk before it is sent, in one
``write``; a file cut short by a crash keeps every whole chunk. A recording
is never overwritten: an actor restarted after a crash writes
``actor-<i>.1.tdat``, then ``.2``, ...
"""

from __future__ import annotations

import os
import struct
import time
import zlib

MAGIC = b"RLTDAT"
FORMAT_VERSION = 2
CHUNK_MAGIC = b"CHNK"
#: The largest chunk body the reader accepts; larger batches are split.
MAX_CHUNK = 16 << 20


def _string(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<Q", len(b)) + b


def header_body(env: str, obs_dim: int, n_actions: int, algo: str, seed: int, actor: int, created_unix_s: int) -> bytes:
    """The bincode body of a ``RecordingHeader``."""
    return (
        _string(env)
        + struct.pack("<HH", obs_dim, n_actions)
        + _string(algo)
        + struct.pack("<QHQ", seed, actor, created_unix_s)
    )


def frame(magic: bytes, body: bytes) -> bytes:
    """``magic``, the body's length (u32 LE), its CRC32 (u32 LE), the body."""
    return magic + struct.pack("<II", len(body), zlib.crc32(body)) + body


def recording_path(directory: str, index: int) -> str:
    """``actor-<index>.tdat`` in ``directory``, or the first free ``actor-<index>.<n>.tdat``
    (a name is taken if anything has it, a symbolic link to nowhere included)."""
    first = os.path.join(directory, f"actor-{index}.tdat")
    if not os.path.lexists(first):
        return first
    n = 1
    while os.path.lexists(os.path.join(directory, f"actor-{index}.{n}.tdat")):
        n += 1
    return os.path.join(directory, f"actor-{index}.{n}.tdat")


class Recording:
    """One actor's open recording: the header written, chunks appended."""

    def __init__(self, directory: str, index: int, env: str, obs_dim: int, n_actions: int, algo: str, seed: int):
        if os.path.exists(directory) and not os.path.isdir(directory):
            raise NotADirectoryError(f"{directory} is not a directory (a recording directory holds one actor-<i>.tdat per actor)")
        os.makedirs(directory, exist_ok=True)
        self.path = recording_path(directory, index)
        self.stride = 32 + 8 * obs_dim
        self.transitions = 0
        body = header_body(env, obs_dim, n_actions, algo, seed, index, int(time.time()))
        preamble = MAGIC + struct.pack("<H", FORMAT_VERSION)
        # "x": never overwrite (another actor of the index may have taken the name since).
        self.file = open(self.path, "xb")
        self.file.write(frame(preamble, body))
        self.file.flush()

    def append(self, batch: bytes | memoryview) -> None:
        """Append one published batch (whole transitions) as one chunk, or as few as fit."""
        data = memoryview(batch).cast("B")
        if len(data) % self.stride:
            raise ValueError(f"a batch of {len(data)} bytes is not whole {self.stride}-byte transitions")
        per_chunk = (MAX_CHUNK // self.stride) * self.stride
        out = b"".join(frame(CHUNK_MAGIC, bytes(data[i : i + per_chunk])) for i in range(0, len(data), per_chunk))
        self.file.write(out)
        self.file.flush()
        self.transitions += len(data) // self.stride

    def close(self) -> None:
        """Make the recording durable and close it."""
        if not self.file.closed:
            self.file.flush()
            os.fsync(self.file.fileno())
            self.file.close()
