"""A JSON-lines environment server on stdin/stdout, speaking the protocol of
the Rust ``launcher env`` driver (``launcher/src/env_driver.rs``), so that
``launcher eval --env gym:...`` can drive a Gymnasium environment.

| request | answer |
|---|---|
| ``{"cmd":"reset","seed":7}`` | ``{"obs":[...]}`` (``env.reset(seed=7)``) |
| ``{"cmd":"reset"}`` | ``{"obs":[...]}`` (continues the env's generator; at start as seed 0) |
| ``{"cmd":"step","action":2}`` | ``{"obs":[...],"reward":r,"terminated":b,"truncated":b}`` |
| anything invalid | ``{"error":"<message>"}`` |

One answer per non-blank line, flushed at once; blank lines are ignored and
end of input ends the session. The ``state`` fields of the Rust driver are
omitted (a Gymnasium env has no portable physical state), and a
``{"cmd":"reset","state":[...]}`` request is answered with an error.
Observations are written as the exact values of their f32s; a non-finite
value is written as ``null`` (JSON cannot carry it). Unknown fields are errors.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from . import envs as envs_mod


def _f32_list(obs) -> list:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(obs, dtype=np.float32).tolist()]


class _Twice(ValueError):
    """A JSON object gave one field twice."""


def _distinct_fields(pairs: list) -> dict:
    """A JSON object as a dict, refused if a field comes twice (as ``launcher env`` refuses it)."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise _Twice(f"field {k!r} is given twice")
        out[k] = v
    return out


class Server:
    def __init__(self, name: str):
        self.name = name
        self.env, self.obs_dim, self.n_actions = envs_mod.make(name)
        self.started = False
        self.done = True

    def answer(self, line: str) -> dict:
        try:
            req = json.loads(line, object_pairs_hook=_distinct_fields)
        except _Twice as e:
            return {"error": str(e)}
        except (ValueError, RecursionError) as e:
            # JSONDecodeError is a ValueError, as are integers too long to read; RecursionError: nesting too deep.
            return {"error": f"not JSON: {type(e).__name__}: {e}"[:300]}
        if not isinstance(req, dict):
            return {"error": "a request is a JSON object"}
        cmd = req.get("cmd")
        if cmd == "reset":
            unknown = set(req) - {"cmd", "seed", "state"}
            if unknown:
                return {"error": f"unknown field(s) {sorted(unknown)} in reset"}
            if "state" in req:
                return {"error": f"{self.name}: reset from a state is not supported for Gymnasium envs"}
            seed = req.get("seed")
            if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
                return {"error": f"seed must be a non-negative integer, got {seed!r}"}
            if seed is None and not self.started:
                seed = 0
            obs, _ = self.env.reset(seed=seed)
            self.started, self.done = True, False
            return {"obs": _f32_list(obs)}
        if cmd == "step":
            unknown = set(req) - {"cmd", "action"}
            if unknown:
                return {"error": f"unknown field(s) {sorted(unknown)} in step"}
            a = req.get("action")
            if not isinstance(a, int) or isinstance(a, bool) or not 0 <= a < self.n_actions:
                return {"error": f"action must be an integer in 0..{self.n_actions}, got {a!r}"}
            if not self.started:
                return {"error": "step before reset"}
            if self.done:
                return {"error": "the episode has ended: send a reset first"}
            obs, r, terminated, truncated, _ = self.env.step(a)
            self.done = bool(terminated or truncated)
            r = float(r)
            return {
                "obs": _f32_list(obs),
                "reward": r if math.isfinite(r) else None,
                "terminated": bool(terminated),
                "truncated": bool(truncated),
            }
        return {"error": f"unknown cmd {cmd!r} (reset or step)"}

    def serve(self, inp=sys.stdin, out=sys.stdout) -> None:
        for line in inp:
            if not line.strip():
                continue
            out.write(json.dumps(self.answer(line), separators=(",", ":")) + "\n")
            out.flush()
        self.env.close()
