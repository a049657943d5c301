"""Effective air gap of a brake element over the rail head (MODEL §3, thesis §3.2).

s(Δy, Δz) = s0 + s_h·(sqrt(1 + (Δy/y_h)²) − 1) + Δz: hyperbolic in the lateral
offset from the rail-head centre line, linear in the vertical lift-off.
"""
from __future__ import annotations

import numpy as np

from .params import AirGap


def air_gap(dy, dz, gap: AirGap):
    """Effective air gap s in m for lateral offset dy and lift-off dz (m)."""
    r = np.asarray(dy) / gap.y_h_m
    return gap.s0_m + gap.s_h_m * (np.sqrt(1.0 + r * r) - 1.0) + dz


def air_gap_dy(dy, gap: AirGap):
    """∂s/∂Δy = (s_h/y_h)·r/sqrt(1+r²), r = Δy/y_h (zero at Δy = 0)."""
    r = np.asarray(dy) / gap.y_h_m
    return gap.s_h_m / gap.y_h_m * r / np.sqrt(1.0 + r * r)


def air_gap_dyy(dy, gap: AirGap):
    """∂²s/∂Δy² = (s_h/y_h²)·(1+r²)^(-3/2)."""
    r = np.asarray(dy) / gap.y_h_m
    return gap.s_h_m / gap.y_h_m**2 * (1.0 + r * r) ** -1.5
