"""Effective air gap of a brake element over the rail head (MODEL §3, thesis §3.2).

s(Δy, Δz) = s0 + s_h·(sqrt(1 + (Δy/y_h)²) − 1) + Δz: hyperbolic in the lateral
offset from the rail-head centre line, linear in the vertical lift-off.

The scalar kernels ``*_k`` are the single implementation (jitted with numba
when available, see ``_jit``); the public functions broadcast numpy arrays
over them.
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import flat, njit, unflat
from .params import AirGap


@njit
def air_gap_k(dy, dz, s0, s_h, y_h):
    """Scalar kernel of :func:`air_gap`."""
    r = dy / y_h
    return s0 + s_h * (math.sqrt(1.0 + r * r) - 1.0) + dz


@njit
def air_gap_dy_k(dy, s_h, y_h):
    """Scalar kernel of :func:`air_gap_dy`."""
    r = dy / y_h
    return s_h / y_h * r / math.sqrt(1.0 + r * r)


@njit
def air_gap_dyy_k(dy, s_h, y_h):
    """Scalar kernel of :func:`air_gap_dyy`."""
    r = dy / y_h
    return s_h / y_h**2 * (1.0 + r * r) ** -1.5


@njit
def _air_gap_arr(dy, dz, s0, s_h, y_h):
    out = np.empty(dy.size)
    for i in range(dy.size):
        out[i] = air_gap_k(dy[i], dz[i], s0, s_h, y_h)
    return out


@njit
def _air_gap_dy_arr(dy, s_h, y_h, order):
    out = np.empty(dy.size)
    for i in range(dy.size):
        out[i] = air_gap_dy_k(dy[i], s_h, y_h) if order == 1 else air_gap_dyy_k(dy[i], s_h, y_h)
    return out


def air_gap(dy, dz, gap: AirGap):
    """Effective air gap s in m for lateral offset dy and lift-off dz (m)."""
    shape, (dy, dz) = flat(dy, dz)
    return unflat(_air_gap_arr(dy, dz, float(gap.s0_m), float(gap.s_h_m), float(gap.y_h_m)), shape)


def air_gap_dy(dy, gap: AirGap):
    """∂s/∂Δy = (s_h/y_h)·r/sqrt(1+r²), r = Δy/y_h (zero at Δy = 0)."""
    shape, (dy,) = flat(dy)
    return unflat(_air_gap_dy_arr(dy, float(gap.s_h_m), float(gap.y_h_m), 1), shape)


def air_gap_dyy(dy, gap: AirGap):
    """∂²s/∂Δy² = (s_h/y_h²)·(1+r²)^(-3/2)."""
    shape, (dy,) = flat(dy)
    return unflat(_air_gap_dy_arr(dy, float(gap.s_h_m), float(gap.y_h_m), 2), shape)
