"""filter.ema: exponential moving average per channel, by a factor per packet or a time constant."""

from __future__ import annotations

from facegraph.engine import ConfigError, Field, Schema

from facegraph.plugins.filters.channels import SmoothingFilter
from facegraph.plugins.filters.smoothing import Ema

DEFAULT_ALPHA = 0.5


class EmaFilter(SmoothingFilter):
    """Exponential moving average per channel: `alpha` per packet, or a time constant `tau` in seconds.

    Set at most one of them (neither = alpha 0.5). `tau` uses packet time `t`, so the
    smoothing is the same at any frame rate; `alpha` moves the output a fixed fraction per packet.
    """

    type_name = "filter.ema"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    config_schema = Schema(
        alpha=Field(float, None, f"fraction of the way to each new value (0 < alpha <= 1); "
                                 f"default {DEFAULT_ALPHA} when tau is not set", min=1e-6, max=1.0),
        tau=Field(float, None, "time constant in seconds (63% of a step after tau)", min=1e-6),
        pose=Field(bool, False, "also smooth the head pose of an Expression"),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if config.alpha is not None and config.tau is not None:
            raise ConfigError("tau", f"set either alpha or tau, not both (found alpha {config.alpha}, "
                                     f"tau {config.tau})")

    def _make(self) -> Ema:
        c = self.config
        return Ema(tau=c.tau) if c.tau is not None else Ema(alpha=c.alpha if c.alpha is not None else DEFAULT_ALPHA)

    def make_smoothers(self):
        return self._make(), self._make()
