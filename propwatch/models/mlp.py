"""The cut-size estimator: the paper's MLP (inputs-32-8-4-outputs, ReLU, MSE, Adadelta).

Inference is a numpy forward pass over the stored weights, so predicting never imports torch;
torch is imported inside :func:`train_mlps` only.
"""

from __future__ import annotations

from collections.abc import Callable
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


def train_mlps(
    x: np.ndarray,
    y: np.ndarray,
    seeds: tuple[int, ...] = (0,),
    hidden: tuple[int, ...] = (32, 8, 4),
    epochs: int = 200,
    lr: float = 0.1,
    val_fraction: float = 0.3,
    batch_size: int = 128,
    threads: int = 1,
    on_epoch: Callable[[float], None] | None = None,
) -> list[tuple[MLP, dict[str, float]]]:
    """Fit one MLP per seed by MSE with Adadelta, each keeping the weights of its best validation epoch.

    Each seed draws its own validation split, initial weights and mini-batch order, exactly as
    one MLP trained alone on that seed would. The members train together as one batched network
    (``torch.baddbmm`` over stacked weights, the loss the sum of the members' MSEs, so each
    member's gradient is its own): the step is dominated by torch's per-call overhead, so three
    members train in about the time of one. Returns per seed the model and a summary
    (train/validation MSE in mm^2, best epoch, sample counts). Single-threaded by default so
    runs are reproducible and share the machine. ``on_epoch`` gets the share of epochs done.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64).reshape(x.shape[0], -1)
    n = x.shape[0]
    if n < 4:
        raise InvalidValueError(f"need at least 4 samples to train an estimator, got {n}")
    if not seeds:
        raise InvalidValueError("need at least one seed to train an estimator")
    import torch  # training only; inference is numpy

    torch.set_num_threads(threads)
    n_val = int(round(val_fraction * n)) if n >= 10 else 0
    splits = []
    for seed in seeds:
        order = np.random.default_rng(seed).permutation(n)
        splits.append((order[n_val:], order[:n_val]))
    scales = []
    for tr, _ in splits:
        x_scale = x[tr].std(axis=0)
        x_scale[x_scale < 1e-12] = 1.0
        scales.append((x[tr].mean(axis=0), x_scale, np.maximum(np.sqrt((y[tr] ** 2).mean(axis=0)), 1.0)))

    def stack(rows: list[np.ndarray]) -> torch.Tensor:
        return torch.as_tensor(np.stack(rows), dtype=torch.float32)

    x_tr = stack([(x[tr] - xm) / xs for (tr, _), (xm, xs, _) in zip(splits, scales)])
    y_tr = stack([y[tr] / ys for (tr, _), (_, _, ys) in zip(splits, scales)])
    if n_val:
        x_va = stack([(x[va] - xm) / xs for (_, va), (xm, xs, _) in zip(splits, scales)])
        y_va = stack([y[va] / ys for (_, va), (_, _, ys) in zip(splits, scales)])
    else:
        x_va, y_va = x_tr, y_tr

    sizes = (x.shape[1], *hidden, y.shape[1])
    inits = []
    for seed in seeds:  # each member's initial weights as torch.nn.Linear draws them for that seed
        torch.manual_seed(seed)
        inits.append([torch.nn.Linear(sizes[i], sizes[i + 1]) for i in range(len(sizes) - 1)])
    # Torch's per-call overhead, not arithmetic, is most of a step, so: every weight and bias is
    # a leaf viewing one flat tensor and its gradient a view of that tensor's gradient, and
    # Adadelta steps the flat tensor (one update instead of one per tensor; the same numbers),
    # and each mini-batch is one index_select over all members' rows.
    n_members = len(seeds)
    shapes = [shape for i in range(len(sizes) - 1) for shape in ((n_members, sizes[i], sizes[i + 1]), (n_members, 1, sizes[i + 1]))]
    flat = torch.cat(
        [
            torch.stack([(m[i].weight.detach().T if j == 0 else m[i].bias.detach()[None, :]) for m in inits]).reshape(-1)
            for i in range(len(sizes) - 1)
            for j in (0, 1)
        ]
    ).requires_grad_()
    flat.grad = torch.zeros_like(flat)
    bounds = np.cumsum([0] + [int(np.prod(shape)) for shape in shapes])
    spans = list(zip(bounds[:-1], bounds[1:], shapes))
    params = [flat.detach()[a:b].view(shape).requires_grad_() for a, b, shape in spans]
    for p, (a, b, shape) in zip(params, spans):
        p.grad = flat.grad[a:b].view(shape)

    def forward(h: torch.Tensor) -> torch.Tensor:
        for i in range(0, len(params), 2):
            h = torch.baddbmm(params[i + 1], h, params[i])
            if i < len(params) - 2:
                h = torch.relu(h)
        return h

    opt = torch.optim.Adadelta([flat], lr=lr)
    gens = [torch.Generator().manual_seed(seed) for seed in seeds]
    n_tr = x_tr.shape[1]
    x_rows, y_rows = x_tr.reshape(n_members * n_tr, -1), y_tr.reshape(n_members * n_tr, -1)
    row0 = torch.arange(n_members)[:, None] * n_tr
    best_val = np.full(n_members, np.inf)
    best_epoch = np.zeros(n_members, dtype=int)
    best = [p.detach().clone() for p in params]
    for epoch in range(epochs):
        perm = torch.stack([torch.randperm(n_tr, generator=g) for g in gens]) + row0
        for i in range(0, n_tr, batch_size):
            rows = perm[:, i : i + batch_size].reshape(-1)
            xb = x_rows.index_select(0, rows).view(n_members, -1, x_rows.shape[1])
            yb = y_rows.index_select(0, rows).view(n_members, -1, y_rows.shape[1])
            flat.grad.zero_()
            ((forward(xb) - yb) ** 2).mean(dim=(1, 2)).sum().backward()
            opt.step()
        with torch.no_grad():
            v = ((forward(x_va) - y_va) ** 2).mean(dim=(1, 2)).numpy()
            for m in np.flatnonzero(v < best_val):
                best_val[m], best_epoch[m] = v[m], epoch + 1
                for b, p in zip(best, params):
                    b[m] = p[m]
        if on_epoch is not None:
            on_epoch((epoch + 1) / epochs)
    out = []
    for m, ((tr, va), (x_mean, x_scale, y_scale)) in enumerate(zip(splits, scales)):
        layers = [b[m].numpy().astype(np.float64) for b in best]
        mlp = MLP(tuple(layers[0::2]), tuple(b[0] for b in layers[1::2]), x_mean, x_scale, y_scale)
        summary = {
            "train_mse_mm2": float(np.mean((mlp.predict(x[tr]) - y[tr]) ** 2)),
            "val_mse_mm2": float(np.mean((mlp.predict(x[va]) - y[va]) ** 2)) if n_val else float("nan"),
            "best_epoch": int(best_epoch[m]),
            "epochs": epochs,
            "n_train": int(tr.size),
            "n_val": int(n_val),
        }
        out.append((mlp, summary))
    return out
