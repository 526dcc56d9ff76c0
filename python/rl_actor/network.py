"""The behaviour network of the run spec in numpy (float32).

The flat parameter buffer is laid out as ``protocol/README.md`` ("The
behaviour network") says: per layer, the ``out × in`` matrix ``W``
column-major (so ``p[off:off+in*out].reshape(in, out)`` gives ``Wᵀ`` and
``y = x @ Wᵀ``), then the ``out`` biases if the spec has them. The spec's
activation (ReLU, code 1, or tanh, code 2) after every layer but the last;
the output is linear.
"""

from __future__ import annotations

import numpy as np

from .spec import ACTIVATION_RELU, ACTIVATION_TANH


class Mlp:
    """A batched forward pass over views into one parameter vector."""

    def __init__(self, sizes: tuple[int, ...] | list[int], bias: bool, activation: int = ACTIVATION_RELU):
        if activation not in (ACTIVATION_RELU, ACTIVATION_TANH):
            raise ValueError(f"unknown activation code {activation}")
        self.sizes = tuple(int(s) for s in sizes)
        self.bias = bias
        self.tanh = activation == ACTIVATION_TANH
        self.n_params = sum(i * o + (o if bias else 0) for i, o in zip(self.sizes, self.sizes[1:]))
        self.params = np.zeros(self.n_params, dtype=np.float32)
        self._layers: list[tuple[np.ndarray, np.ndarray | None]] = []
        off = 0
        for i, o in zip(self.sizes, self.sizes[1:]):
            w = self.params[off : off + i * o].reshape(i, o)
            off += i * o
            b = None
            if bias:
                b = self.params[off : off + o]
                off += o
            self._layers.append((w, b))

    def load(self, flat: np.ndarray) -> None:
        """Copy a flat parameter buffer of ``n_params`` float32 values in."""
        if flat.shape != (self.n_params,):
            raise ValueError(f"weights of {flat.shape[0]} values, the network has {self.n_params}")
        np.copyto(self.params, flat)

    def forward(self, x: np.ndarray) -> np.ndarray:
        """Outputs for a batch ``x`` of shape ``(K, sizes[0])``: shape ``(K, sizes[-1])``."""
        y = np.asarray(x, dtype=np.float32)
        last = len(self._layers) - 1
        for n, (w, b) in enumerate(self._layers):
            y = y @ w
            if b is not None:
                y += b
            if n < last:
                if self.tanh:
                    np.tanh(y, out=y)
                else:
                    np.maximum(y, 0.0, out=y)
        return y
