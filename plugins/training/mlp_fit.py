"""The paper's rig mapper, trained in numpy: Linear -> LeakyReLU -> Linear -> Clamp(0, 1).

No torch at run time: forward and backward passes are a few matrix products, and Adam is a
dozen lines. Initialisation follows PyTorch's nn.Linear default (uniform in +-1/sqrt(fan_in)),
so results compare with the paper's PyTorch setting. The activation (relu / leaky_relu) and
the output clamp are switchable for the paper's ablation (Table 1).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

LEAKY_SLOPE = 0.01  # nn.LeakyReLU's default negative slope


@dataclass
class MLPConfig:
    """Network shape and optimiser settings."""

    hidden: int = 256
    activation: str = "leaky_relu"  # or "relu"
    clamp: bool = True
    learning_rate: float = 1e-3
    epochs: int = 300
    batch_size: int = 256
    weight_decay: float = 0.0
    patience: int = 40  # epochs without validation improvement before stopping
    seed: int = 0
    # Clamp's gradient: "exact" (torch.clamp: zero outside [0, 1]) or "through" (also pass it where
    # the raw output is outside [0, 1] on the wrong side of a target inside, e.g. raw -0.3 for a
    # target 0.6: exact gives no gradient there, so an active shape predicted below 0 never recovers).
    clamp_gradient: str = "through"
    # train on inputs scaled to zero mean and unit spread, then fold the scaling into the first layer
    # (the exported network is unchanged in shape): offsets of a few hundredths and scores near 1
    # then learn at one rate
    standardize: bool = True
    # wide inputs (landmark offsets: 1,434) are first projected on their `components` principal
    # directions (whitened), fitted on the training inputs and folded into the first layer as well:
    # the exported network keeps its shape, and each epoch costs a fraction (0 = no projection)
    components: int = 256


@dataclass
class MLP:
    """Weights of the two layers; `predict` is the exact function the ONNX export computes."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    activation: str = "leaky_relu"
    clamp: bool = True

    @classmethod
    def initialise(cls, n_in: int, n_out: int, config: MLPConfig) -> "MLP":
        rng = np.random.default_rng(config.seed)

        def linear(fan_in: int, fan_out: int):
            bound = 1.0 / np.sqrt(fan_in)
            return (rng.uniform(-bound, bound, (fan_in, fan_out)).astype(np.float32),
                    rng.uniform(-bound, bound, fan_out).astype(np.float32))

        w1, b1 = linear(n_in, config.hidden)
        w2, b2 = linear(config.hidden, n_out)
        return cls(w1, b1, w2, b2, config.activation, config.clamp)

    def _act(self, z: np.ndarray) -> np.ndarray:
        return np.maximum(z, 0) if self.activation == "relu" else np.where(z > 0, z, LEAKY_SLOPE * z)

    def predict(self, x: np.ndarray) -> np.ndarray:
        y = self._act(x @ self.w1 + self.b1) @ self.w2 + self.b2
        return np.clip(y, 0.0, 1.0) if self.clamp else y

    def params(self) -> list[np.ndarray]:
        return [self.w1, self.b1, self.w2, self.b2]

    def fold_input_map(self, mean: np.ndarray, matrix: np.ndarray) -> None:
        """Make predict(x) equal what predict((x - mean) @ matrix) was: fold the input map into layer 1."""
        w1 = matrix.astype(np.float64) @ self.w1
        self.b1 = (self.b1 - mean @ w1).astype(np.float32)
        self.w1 = w1.astype(np.float32)


def input_map(x: np.ndarray, components: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(mean, matrix) so that (x - mean) @ matrix has zero mean and unit spread per column.

    Each column is first divided by its spread (a near-constant column by a floor of 5 % of the
    median spread, so its noise is not blown up); with `components` below the input width,
    the scaled inputs are then projected on that many principal directions, whitened.
    """
    mean = x.mean(0).astype(np.float64)
    std = x.std(0).astype(np.float64)
    scale = 1.0 / np.maximum(std, 0.05 * float(np.median(std)) + 1e-8)
    matrix = np.diag(scale)
    if components and components < x.shape[1]:
        scaled = (x - mean) * scale
        # principal directions from the covariance (inputs x inputs): a few seconds less than an SVD
        # of the whole (samples x inputs) matrix
        variance, vectors = np.linalg.eigh(scaled.T @ scaled / len(x))
        order = np.argsort(variance)[::-1][:components]
        spread = np.sqrt(np.maximum(variance[order], 0.0))
        keep = spread > 1e-4 * spread[0]   # fewer samples than inputs: drop the empty directions
        matrix = matrix @ (vectors[:, order[keep]] / spread[keep])
    return mean, matrix


@dataclass
class TrainResult:
    model: MLP
    epochs_run: int
    best_epoch: int
    train_mse: float
    val_mse: float
    val_mae: float
    seconds: float
    history: list[tuple[int, float, float]] = field(default_factory=list)  # (epoch, train mse, val mae)


def _gradients(model: MLP, x: np.ndarray, y: np.ndarray, through: bool = False) -> tuple[float, list[np.ndarray]]:
    """MSE loss and its gradients; clamp passes gradient only inside [0, 1] (as torch.clamp), and with
    `through` also where the raw output lies beyond 0 or 1 while the target does not (straight-through)."""
    z1 = x @ model.w1 + model.b1
    h = model._act(z1)
    out = h @ model.w2 + model.b2
    pred = np.clip(out, 0.0, 1.0) if model.clamp else out
    diff = pred - y
    loss = float(np.mean(diff * diff))
    g_out = (2.0 / diff.size) * diff
    if model.clamp:
        keep = (out > 0.0) & (out < 1.0)
        if through:
            keep |= ((out <= 0.0) & (y > 0.0)) | ((out >= 1.0) & (y < 1.0))
            g_out = (2.0 / diff.size) * (out - y)  # the raw output's error: it points back into range
        g_out = g_out * keep
    g_w2 = h.T @ g_out
    g_b2 = g_out.sum(0)
    g_h = g_out @ model.w2.T
    if model.activation == "relu":
        g_z1 = g_h * (z1 > 0)
    else:
        g_z1 = g_h * np.where(z1 > 0, 1.0, LEAKY_SLOPE).astype(np.float32)
    g_w1 = x.T @ g_z1
    g_b1 = g_z1.sum(0)
    return loss, [g_w1, g_b1, g_w2, g_b2]


def train(x_train: np.ndarray, y_train: np.ndarray, x_val: np.ndarray, y_val: np.ndarray,
          config: MLPConfig, progress=None) -> TrainResult:
    """Fit with Adam on minibatches; keep the weights of the best validation MAE (early stopping).

    `progress(epoch, train_mse, val_mae)` is called once per epoch when given. BLAS runs on one
    thread: a minibatch's products are too small to split, and two BLAS threads on a busy machine
    made each epoch many times slower (docs/benchmarks.md, stage 2 and training).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return _train(x_train, y_train, x_val, y_val, config, progress)


def _train(x_train, y_train, x_val, y_val, config: MLPConfig, progress) -> TrainResult:
    started = time.monotonic()
    x_train, y_train = x_train.astype(np.float32), y_train.astype(np.float32)
    x_val, y_val = x_val.astype(np.float32), y_val.astype(np.float32)
    if config.standardize:
        mean, matrix = input_map(x_train, config.components)
        x_train = ((x_train - mean) @ matrix).astype(np.float32)
        x_val = ((x_val - mean) @ matrix).astype(np.float32)
    model = MLP.initialise(x_train.shape[1], y_train.shape[1], config)
    rng = np.random.default_rng(config.seed + 1)
    params = model.params()
    m = [np.zeros_like(p) for p in params]
    v = [np.zeros_like(p) for p in params]
    beta1, beta2, eps = 0.9, 0.999, 1e-8
    step = 0
    best = (np.inf, 0, [p.copy() for p in params])
    history = []
    train_mse = np.inf
    epoch = 0
    for epoch in range(1, config.epochs + 1):
        order = rng.permutation(len(x_train))
        losses = []
        for start in range(0, len(order), config.batch_size):
            idx = order[start:start + config.batch_size]
            loss, grads = _gradients(model, x_train[idx], y_train[idx], config.clamp_gradient == "through")
            losses.append(loss)
            step += 1
            lr_t = config.learning_rate * np.sqrt(1 - beta2 ** step) / (1 - beta1 ** step)
            for p, g, mi, vi in zip(params, grads, m, v):
                if config.weight_decay:
                    g = g + config.weight_decay * p
                mi *= beta1
                mi += (1 - beta1) * g
                vi *= beta2
                vi += (1 - beta2) * g * g
                p -= (lr_t * mi / (np.sqrt(vi) + eps)).astype(np.float32)
        train_mse = float(np.mean(losses))
        val_mae = float(np.mean(np.abs(np.clip(model.predict(x_val), 0, 1) - y_val)))
        history.append((epoch, train_mse, val_mae))
        if progress is not None:
            progress(epoch, train_mse, val_mae)
        if val_mae < best[0]:
            best = (val_mae, epoch, [p.copy() for p in params])
        elif epoch - best[1] >= config.patience:
            break
    for p, saved in zip(params, best[2]):
        p[...] = saved
    pred = np.clip(model.predict(x_val), 0, 1)
    if config.standardize:
        model.fold_input_map(mean, matrix)
    return TrainResult(model, epoch, best[1], train_mse, float(np.mean((pred - y_val) ** 2)),
                       float(np.mean(np.abs(pred - y_val))), time.monotonic() - started, history)
