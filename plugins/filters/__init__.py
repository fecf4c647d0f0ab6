"""Filters for Weights and Expression streams: smoothing, remapping, calibration, mirroring, hold.

Every node here has one input `in` (Weights or Expression) and one output `out` of the
same type, so they chain in any order. Each replaces NaN/inf values by the last good value
of that channel (counted as an error) before doing anything else. animate.peak (peak.py), which
makes peaks out of still values, shares their per-channel plumbing (channels.py).
"""

from facegraph.engine.hookspecs import hookimpl


@hookimpl
def facegraph_node_types():
    """This family's node types; imported here, not at package import, so that a module of
    the family can import another family's module without a cycle."""
    from facegraph.plugins.filters.calibrate import CalibrateFilter
    from facegraph.plugins.filters.ema import EmaFilter
    from facegraph.plugins.filters.hold import HoldFilter
    from facegraph.plugins.filters.mirror import MirrorFilter
    from facegraph.plugins.filters.one_euro import OneEuroFilter
    from facegraph.plugins.filters.peak import PeakNode
    from facegraph.plugins.filters.remap import RemapFilter
    return [CalibrateFilter, EmaFilter, HoldFilter, MirrorFilter, OneEuroFilter, PeakNode, RemapFilter]
