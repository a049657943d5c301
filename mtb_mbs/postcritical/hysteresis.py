"""The two-jump hysteresis of Paper E in a slow braking and a slow acceleration (thesis
§3.5.3): on a two-jump branch the small cycles from the upper Hopf point fold at LPC_a onto
the unstable part of the large stick-slip cycles, which exist up to their fold LPC_b > LPC_a;
on the low-velocity side the large cycles end at LPC_c and the small ones at LPC_d > LPC_c.
A braking (falling v_v) on the small cycle therefore jumps up to the large cycle just below
LPC_a and back down to the small cycle or the equilibrium just below LPC_c; an acceleration
(rising v_v) jumps up just above LPC_d and down just above LPC_b.  The slow passage lags each
jump behind its fold by an amount that shrinks with the rate.

:func:`sweep_jumps` simulates one sweep (``stability.timesim.simulate_sweep``) and returns the
velocity where the envelope crosses the mean of the two attractors' amplitudes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtb_mbs.stability.timesim import SweepResult, simulate_sweep

KMH = 1.0 / 3.6


@dataclass
class Sweep:
    result: SweepResult
    v_env: np.ndarray          # m/s, window centres
    amplitude: np.ndarray      # half peak-to-peak of the measured coordinate per window
    jumps_kmh: list            # velocities where the envelope crosses ``threshold``
    threshold: float

    def crossings(self, threshold: float, v_lo_kmh: float = -np.inf, v_hi_kmh: float = np.inf) -> list:
        """Velocities [km/h], in sweep order, where the envelope crosses ``threshold`` inside
        (v_lo, v_hi) (one window per side of a two-jump branch: the attractors' amplitudes
        differ between the upper and the lower hysteresis)."""
        v, a = self.v_env / KMH, self.amplitude
        s = np.sign(a - threshold)
        out = []
        for i in np.flatnonzero(s[:-1] * s[1:] < 0):
            w = (threshold - a[i]) / (a[i + 1] - a[i])
            vc = float(v[i] + w * (v[i + 1] - v[i]))
            if v_lo_kmh < vc < v_hi_kmh:
                out.append(vc)
        return out


def sweep_jumps(system, v_start_kmh: float, v_end_kmh: float, accel_m_s2: float, x_init, *,
                threshold: float, coord: int = 0, window_s: float = 0.1, **kw) -> Sweep:
    """Sweep v_v from v_start to v_end at |accel_m_s2| from x_init; the velocities [km/h] where
    the vibration envelope crosses ``threshold`` (e.g. the mean of the small and the large
    cycle's amplitude), in sweep order."""
    r = simulate_sweep(system, v_start_kmh * KMH, v_end_kmh * KMH, accel_m_s2, x_init=x_init, **kw)
    v, a = r.envelope(coord, window_s)
    sw = Sweep(result=r, v_env=v, amplitude=a, jumps_kmh=[], threshold=float(threshold))
    sw.jumps_kmh = sw.crossings(threshold)
    return sw
