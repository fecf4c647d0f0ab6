"""source.sine: synthetic Weights for running and measuring graphs without any device."""

from __future__ import annotations

import math

import numpy as np

from facegraph.engine import Field, Output, Schema, Source
from facegraph.values.ports import WEIGHTS
from facegraph.values.weights import Weights


class SineSource(Source):
    """Sine waves on named channels, with optional noise; a test signal for any Weights graph.

    Channel i at frame n is 0.5 + 0.5*sin(2*pi*freq*n/rate + i*pi/4) (+ noise, clipped to
    [0, 1]), where rate = fps, or 30 when fps is 0.
    """

    type_name = "source.sine"
    outputs = {"weights": Output(WEIGHTS, "one value per name")}
    config_schema = Schema(
        names=Field(list, ["a", "b", "c"], "channel names", items=str),
        fps=Field(float, 30.0, "frames per second; 0 = as fast as downstream accepts", min=0),
        count=Field(int, 0, "frames to emit; 0 = forever", min=0),
        freq=Field(float, 0.5, "sine frequency in Hz", min=0),
        noise=Field(float, 0.0, "standard deviation of added Gaussian noise", min=0),
        seed=Field(int, 0, "random seed of the noise"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        from facegraph.engine.errors import ConfigError

        if not config.names:
            raise ConfigError("names", "expected at least one channel name")
        if len(set(config.names)) != len(config.names):
            raise ConfigError("names", "channel names must be unique")

    def total(self) -> int | None:
        return self.config.count or None

    BLOCK = 256  # frames computed per numpy call: per-frame numpy overhead would dominate

    def clean_block(self, first: int, count: int) -> np.ndarray:
        """The noise-free signal for frames first..first+count-1, shape (count, channels)."""
        rate = self.config.fps or 30.0
        n = np.arange(first, first + count, dtype=np.float64)[:, None]
        offsets = np.arange(len(self.config.names)) * (math.pi / 4)
        return 0.5 + 0.5 * np.sin(2 * math.pi * self.config.freq * n / rate + offsets)

    def clean_value(self, n: int) -> np.ndarray:
        """The noise-free signal at frame n (tests compare filters against it)."""
        return self.clean_block(n, 1)[0].astype(np.float32)

    def produce(self):
        cfg = self.config
        names = tuple(cfg.names)
        rng = np.random.default_rng(cfg.seed)
        pace = self.ctx.pacer(cfg.fps)
        n = 0
        block = np.empty((0, len(names)), np.float32)
        while cfg.count == 0 or n < cfg.count:
            if not pace.wait(n):
                return
            row = n % self.BLOCK
            if row == 0:
                values = self.clean_block(n, self.BLOCK)
                if cfg.noise > 0:
                    values = np.clip(values + rng.normal(0.0, cfg.noise, values.shape), 0.0, 1.0)
                block = values.astype(np.float32)
                block.setflags(write=False)  # rows become read-only views, shared safely
            # stamped with the frame clock, not the moment the thread woke: takes are whole frames apart
            yield self.packet(Weights(names, block[row]), n, pace.due(n), captured=True)
            n += 1
