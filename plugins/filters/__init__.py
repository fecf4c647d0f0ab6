"""Filters for Weights and Expression streams: smoothing, remapping, calibration, mirroring, hold.

Every node here has one input `in` (Weights or Expression) and one output `out` of the
same type, so they chain in any order. Each replaces NaN/inf values by the last good value
of that channel (counted as an error) before doing anything else. animate.peak (peak.py), which
makes peaks out of still values, shares their per-channel plumbing (channels.py).
"""

from facegraph.engine.hookspecs import hookimpl, imported


@hookimpl
def facegraph_node_types():
    """This family's node types."""
    return imported(
        "facegraph.plugins.filters.calibrate:CalibrateFilter",
        "facegraph.plugins.filters.ema:EmaFilter",
        "facegraph.plugins.filters.hold:HoldFilter",
        "facegraph.plugins.filters.mirror:MirrorFilter",
        "facegraph.plugins.filters.one_euro:OneEuroFilter",
        "facegraph.plugins.filters.peak:PeakNode",
        "facegraph.plugins.filters.remap:RemapFilter")
