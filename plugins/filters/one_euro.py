"""filter.one_euro: the 1-euro filter per channel, on packet time `t`, optionally on head pose too."""

from __future__ import annotations

from facegraph.engine import Field, Schema

from facegraph.plugins.filters.channels import SmoothingFilter
from facegraph.plugins.filters.smoothing import OneEuro


class OneEuroFilter(SmoothingFilter):
    """1-euro smoothing per channel (Casiez et al. 2012): low jitter when still, low lag when moving.

    Uses packet time `t`, never the wall clock, so a replayed take filters exactly like the
    live one. With `pose: true` the head pose (angles in degrees, translation, rotation) is
    filtered too, with its own `pose_min_cutoff` / `pose_beta` (its units are degrees, not 0..1).
    """

    type_name = "filter.one_euro"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    config_schema = Schema(
        min_cutoff=Field(float, 1.0, "cutoff (Hz) when the signal is still: lower = less jitter, more lag",
                         min=1e-6),
        beta=Field(float, 5.0, "how fast the cutoff rises with speed (s per unit): higher = less lag",
                   min=0),
        d_cutoff=Field(float, 1.0, "cutoff (Hz) of the speed estimate", min=1e-6),
        pose=Field(bool, False, "also filter the head pose of an Expression"),
        pose_min_cutoff=Field(float, 1.0, "min_cutoff for the pose channels (Hz)", min=1e-6),
        pose_beta=Field(float, 0.01, "beta for the pose channels (per degree/s)", min=0),
    )

    def make_smoothers(self):
        c = self.config
        return (OneEuro(c.min_cutoff, c.beta, c.d_cutoff),
                OneEuro(c.pose_min_cutoff, c.pose_beta, c.d_cutoff))
