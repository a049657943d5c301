"""Solution branches of a one-parameter continuation and their special points
(thesis §3.5.1, MODEL §7; labels as in MatCont / BifurcationKit).

A :class:`Branch` holds, per continuation point, the parameter value, a scalar
measure [x] of the solution (bifurcation-diagram ordinate: e.g. α0 of an
equilibrium, max α or the amplitude of a cycle), the period (cycles), the
stability flag and the eigenvalues (equilibria) or non-trivial Floquet
multipliers (cycles).  Special points carry the standard labels

* ``"H"``   Hopf: a complex pair of eigenvalues crosses the imaginary axis;
* ``"LP"``  fold of equilibria: a real eigenvalue crosses 0 (dp/ds = 0);
* ``"BP"``  branch point of equilibria: det of the augmented Jacobian changes sign
  without a fold;
* ``"LPC"`` fold of cycles: a real Floquet multiplier crosses +1 (dp/ds = 0);
* ``"NS"``  Neimark–Sacker: a complex pair of multipliers crosses |μ| = 1;
* ``"PD"``  period doubling: a real multiplier crosses −1;
* ``"BPC"`` branch point of cycles (augmented-Jacobian determinant, no fold).

Velocities are in m/s inside; ``special_points`` also reports km/h.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

KMH = 1.0 / 3.6  # m/s per km/h

LABELS = ("H", "LP", "BP", "LPC", "NS", "PD", "BPC")


@dataclass
class SpecialPoint:
    """One detected (and refined) bifurcation point on a branch."""
    label: str
    param: float                 # parameter value (SI; m/s for the velocity)
    measure: float               # branch measure at the point
    period_s: float = np.nan     # cycles: period; Hopf: 2π/ω
    index: int = -1              # branch index just before the point
    x: np.ndarray | None = None  # state (equilibrium) or section point (cycle)
    eigvec: np.ndarray | None = None   # Hopf: critical eigenvector (complex)
    values: np.ndarray | None = None   # eigenvalues / multipliers at the point

    @property
    def freq_hz(self) -> float:
        return float(1.0 / self.period_s) if np.isfinite(self.period_s) and self.period_s > 0 else np.nan

    def as_dict(self, param_name: str = "v_v") -> dict:
        d = {"label": self.label, "param": float(self.param), "param_name": param_name,
             "measure": float(self.measure), "period_s": _f(self.period_s),
             "freq_hz": _f(self.freq_hz), "index": int(self.index)}
        if param_name == "v_v":
            d["v_kmh"] = float(self.param / KMH)
        return d


def _jsonable(v):
    return v if isinstance(v, (str, bool, int)) else _f(v)


def _f(x):
    x = float(x)
    return x if np.isfinite(x) else None


@dataclass
class Branch:
    """A continued branch of equilibria (``kind="equilibrium"``) or periodic
    orbits (``kind="cycle"``).  Arrays are indexed by continuation step."""
    kind: str
    param_name: str
    param: np.ndarray            # (m,) parameter values
    measure: np.ndarray          # (m,) scalar measure [x]
    stable: np.ndarray           # (m,) bool
    values: list                 # per point: eigenvalues (equilibria) / non-trivial multipliers (cycles)
    states: np.ndarray           # (m, n) equilibrium states / section points
    period_s: np.ndarray | None = None     # (m,) cycles only
    amplitude: np.ndarray | None = None    # (m,) cycles: half peak-to-peak of the measured coordinate
    measure_min: np.ndarray | None = None  # (m,) cycles: min of the measured coordinate (Fig. 10b)
    trivial_multiplier: np.ndarray | None = None  # (m,) cycles: the Floquet multiplier ≈ 1
    arclength: np.ndarray | None = None
    points: list = field(default_factory=list)    # SpecialPoint list, ordered along the branch
    measure_name: str = ""
    stop_reason: str = ""
    orbits: list | None = None   # cycles (collocation): the orbit of every point (CollocationOrbit)
    stats: dict = field(default_factory=dict)   # work counters and wall time of the continuation

    @property
    def complete(self) -> bool:
        """False when the continuation stopped on its budget (max_steps,
        max_wall_s): the branch is then a partial one (see stop_reason)."""
        return "budget" not in self.stop_reason

    def __len__(self) -> int:
        return int(np.size(self.param))

    @property
    def param_kmh(self) -> np.ndarray:
        return np.asarray(self.param) / KMH

    def special_points(self, label: str | None = None) -> list[dict]:
        """[(label, value SI, km/h if the parameter is the velocity, period,
        frequency)] as dicts, in branch order (optionally one label only)."""
        return [p.as_dict(self.param_name) for p in self.points if label is None or p.label == label]

    def of(self, label: str) -> list[SpecialPoint]:
        return [p for p in self.points if p.label == label]

    def to_dict(self) -> dict:
        """JSON-able summary (lists, None for NaN)."""
        def lst(a):
            return None if a is None else [_f(v) for v in np.asarray(a, float)]
        vals = []
        for v in self.values:
            v = np.asarray(v)
            vals.append({"re": v.real.tolist(), "im": v.imag.tolist()})
        d = {"kind": self.kind, "param_name": self.param_name, "param": lst(self.param),
             "measure_name": self.measure_name, "measure": lst(self.measure),
             "stable": [bool(s) for s in self.stable], "values": vals,
             "period_s": lst(self.period_s), "amplitude": lst(self.amplitude),
             "measure_min": lst(self.measure_min),
             "trivial_multiplier": lst(self.trivial_multiplier),
             "special_points": self.special_points(), "stop_reason": self.stop_reason,
             "complete": self.complete, "stats": {k: _jsonable(v) for k, v in self.stats.items()}}
        if self.param_name == "v_v":
            d["v_kmh"] = lst(self.param_kmh)
        return d

    def plot(self, ax=None, *, kmh: bool | None = None, color=None, label: str | None = None,
             measure=None):
        """Bifurcation diagram: stable parts solid, unstable dashed, special
        points marked and labelled.  ``measure`` overrides the ordinate
        (array of len(branch)).  Returns the axes."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots()
        kmh = (self.param_name == "v_v") if kmh is None else kmh
        p = self.param_kmh if kmh else np.asarray(self.param)
        color = color or ("C0" if self.kind == "equilibrium" else "C1")
        ys = [np.asarray(self.measure if measure is None else measure, float)]
        if measure is None and self.measure_min is not None:
            ys.append(np.asarray(self.measure_min, float))
        for k, y in enumerate(ys):
            self._plot_line(ax, p, y, color, label if k == 0 else None)
        for sp in self.points:
            xv = sp.param / KMH if kmh else sp.param
            ax.plot([xv], [sp.measure], "o", color="k", ms=4)
            ax.annotate(sp.label, (xv, sp.measure), textcoords="offset points", xytext=(4, 4),
                        fontsize=8)
        ax.set_xlabel("v_v [km/h]" if kmh else self.param_name)
        if self.measure_name:
            ax.set_ylabel(self.measure_name)
        return ax

    def _plot_line(self, ax, p, y, color, label):
        st = np.asarray(self.stable, bool)
        first = True
        i = 0
        m = len(p)
        if m == 1:
            ax.plot(p, y, "o" if st[0] else "x", color=color, label=label)
        while i < m - 1:
            j = i
            while j < m - 1 and st[j + 1] == st[i]:
                j += 1
            seg = slice(i, min(j + 2, m))
            ax.plot(p[seg], y[seg], "-" if st[i] else "--", color=color, lw=1.5,
                    label=(label if first else None))
            first = False
            i = j + 1
