"""The cut-size estimator: the paper's MLP (inputs-32-8-4-outputs, ReLU, MSE, Adadelta).

Inference is a numpy forward pass over the stored weights, so predicting never imports torch;
torch is imported inside :func:`train_mlp` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from propwatch.errors import InvalidValueError, ModelError


@dataclass(frozen=True)
class MLP:
    """Standardised inputs -> ReLU hidden layers -> linear outputs scaled back to mm."""

    weights: tuple[np.ndarray, ...]  # (in, out) per layer
    biases: tuple[np.ndarray, ...]
    x_mean: np.ndarray
    x_scale: np.ndarray
    y_scale: np.ndarray

    @property
    def n_inputs(self) -> int:
        return int(self.weights[0].shape[0])

    @property
    def n_outputs(self) -> int:
        return int(self.weights[-1].shape[1])

    def predict(self, x: np.ndarray) -> np.ndarray:
        """(W, outputs) estimates for (W, inputs) features."""
        h = (np.asarray(x, dtype=np.float64) - self.x_mean) / self.x_scale
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w + b
            if i < last:
                np.maximum(h, 0.0, out=h)
        return h * self.y_scale

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        out = {f"{prefix}x_mean": self.x_mean, f"{prefix}x_scale": self.x_scale, f"{prefix}y_scale": self.y_scale}
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            out[f"{prefix}w{i}"] = w
            out[f"{prefix}b{i}"] = b
        return out

    @classmethod
    def from_arrays(cls, arrays: Any, prefix: str) -> MLP:
        try:
            n = sum(1 for k in arrays if k.startswith(f"{prefix}w"))
            ws = tuple(np.asarray(arrays[f"{prefix}w{i}"], dtype=np.float64) for i in range(n))
            bs = tuple(np.asarray(arrays[f"{prefix}b{i}"], dtype=np.float64) for i in range(n))
            mlp = cls(ws, bs, *(np.asarray(arrays[f"{prefix}{k}"], dtype=np.float64) for k in ("x_mean", "x_scale", "y_scale")))
        except KeyError as exc:
            raise ModelError(f"model file lacks MLP array {exc}") from None
        if n == 0 or any(w.shape[1] != b.shape[0] for w, b in zip(ws, bs)) or any(
            a.shape[1] != b.shape[0] for a, b in zip(ws[:-1], ws[1:])
        ):
            raise ModelError(f"model file has inconsistent MLP layers under {prefix!r}")
        return mlp


@dataclass(frozen=True)
class MLPAverage:
    """The mean estimate of MLPs trained alike on other seeds (one member: the paper's MLP)."""

    members: tuple[MLP, ...]

    @property
    def n_inputs(self) -> int:
        return self.members[0].n_inputs

    @property
    def n_outputs(self) -> int:
        return self.members[0].n_outputs

    def predict(self, x: np.ndarray) -> np.ndarray:
        """(W, outputs) mean of the members' estimates for (W, inputs) features."""
        out = self.members[0].predict(x)
        for m in self.members[1:]:
            out += m.predict(x)
        return out / len(self.members)

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for k, m in enumerate(self.members):
            out.update(m.to_arrays(f"{prefix}{k}/"))
        return out

    @classmethod
    def from_arrays(cls, arrays: Any, prefix: str) -> MLPAverage:
        """Members under ``prefix0/``, ``prefix1/`` ...; files of format 2 and 3 hold one MLP
        directly under ``prefix``."""
        if f"{prefix}w0" in arrays:
            return cls((MLP.from_arrays(arrays, prefix),))
        n = 0
        while f"{prefix}{n}/w0" in arrays:
            n += 1
        if n == 0:
            raise ModelError(f"model file lacks the MLP arrays under {prefix!r}")
        members = tuple(MLP.from_arrays(arrays, f"{prefix}{k}/") for k in range(n))
        if len({(m.n_inputs, m.n_outputs) for m in members}) != 1:
            raise ModelError(f"model file has MLPs of different shapes under {prefix!r}")
        return cls(members)


def train_mlp(
    x: np.ndarray,
    y: np.ndarray,
    hidden: tuple[int, ...] = (32, 8, 4),
    epochs: int = 200,
    lr: float = 0.1,
    val_fraction: float = 0.3,
    batch_size: int = 128,
    seed: int = 0,
    threads: int = 1,
) -> tuple[MLP, dict[str, float]]:
    """Fit the MLP by MSE with Adadelta, keeping the weights of the best validation epoch.

    Returns the model and a summary (train/validation MSE in mm^2, best epoch, sample counts).
    Seeded and single-threaded by default so runs are reproducible and share the machine.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64).reshape(x.shape[0], -1)
    if x.shape[0] < 4:
        raise InvalidValueError(f"need at least 4 samples to train an estimator, got {x.shape[0]}")
    import torch  # training only; inference is numpy

    torch.set_num_threads(threads)
    rng = np.random.default_rng(seed)
    order = rng.permutation(x.shape[0])
    n_val = int(round(val_fraction * x.shape[0])) if x.shape[0] >= 10 else 0
    val, tr = order[:n_val], order[n_val:]
    x_mean = x[tr].mean(axis=0)
    x_scale = x[tr].std(axis=0)
    x_scale[x_scale < 1e-12] = 1.0
    y_scale = np.maximum(np.sqrt((y[tr] ** 2).mean(axis=0)), 1.0)
    xs = torch.as_tensor((x - x_mean) / x_scale, dtype=torch.float32)
    ys = torch.as_tensor(y / y_scale, dtype=torch.float32)

    torch.manual_seed(seed)
    sizes = (x.shape[1], *hidden, y.shape[1])
    layers: list[torch.nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(torch.nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(torch.nn.ReLU())
    net = torch.nn.Sequential(*layers)
    opt = torch.optim.Adadelta(net.parameters(), lr=lr)
    loss_fn = torch.nn.MSELoss()
    gen = torch.Generator().manual_seed(seed)
    x_tr, y_tr = xs[tr], ys[tr]
    x_va, y_va = (xs[val], ys[val]) if n_val else (x_tr, y_tr)
    best = (float("inf"), 0, [p.detach().clone() for p in net.parameters()])
    for epoch in range(epochs):
        perm = torch.randperm(x_tr.shape[0], generator=gen)
        for i in range(0, x_tr.shape[0], batch_size):
            idx = perm[i : i + batch_size]
            opt.zero_grad()
            loss_fn(net(x_tr[idx]), y_tr[idx]).backward()
            opt.step()
        with torch.no_grad():
            v = float(loss_fn(net(x_va), y_va))
        if v < best[0]:
            best = (v, epoch + 1, [p.detach().clone() for p in net.parameters()])
    params = [p.numpy().astype(np.float64) for p in best[2]]
    mlp = MLP(tuple(p.T.copy() for p in params[0::2]), tuple(params[1::2]), x_mean, x_scale, y_scale)
    res_tr = mlp.predict(x[tr]) - y[tr]
    summary = {
        "train_mse_mm2": float(np.mean(res_tr**2)),
        "val_mse_mm2": float(np.mean((mlp.predict(x[val]) - y[val]) ** 2)) if n_val else float("nan"),
        "best_epoch": best[1],
        "epochs": epochs,
        "n_train": int(tr.size),
        "n_val": int(n_val),
    }
    return mlp, summary
