"""The supply side of a run: source voltages, currents and the electric power the coils draw, and with
active control (scenario [control], ``mbs.full_control``) the controller's voltage offsets and power —
the summary blocks (``supply.png`` is drawn by :mod:`mtb_mbs.report.plots`).

P_supply = Σ_s u_s I_s is the electric power delivered by the sources to the coils and their wiring;
P_control = Σ_s Δu_s I_s the share of the controller's voltage offsets. Peak = max |·| and RMS are
taken over the supply-on window (the same analysis window as the oscillation measures); the RMS of
Δu and of P_control − mean measure the alternating part the chopper must supply.
"""
from __future__ import annotations

import numpy as np


def _rms(x, axis=0):
    x = np.asarray(x, float)
    return np.sqrt(np.mean(x * x, axis=axis)) if x.size else np.nan


TRANSIENT_S = 0.2   # the initial perturbation's kick (all frame modes) is left out of the peaks


def supply_summary(res, rows: dict, window: slice) -> dict:
    """{"supply": {...}, "control": {...} or None} for summary.json; over the analysis window without its
    first TRANSIENT_S (the scenario's initial yaw perturbation excites every frame mode for a moment)."""
    sup = res.scenario.params.supply
    t_all = np.asarray(rows["t"])
    i0 = int(np.searchsorted(t_all, t_all[window][0] + TRANSIENT_S)) if len(t_all[window]) else 0
    if i0 < (window.stop or len(t_all)) - 10:
        window = slice(i0, window.stop)
    from electromagnetics.circuit import SOURCE_NAMES
    names = list(SOURCE_NAMES[sup.wiring])
    u = np.asarray(rows["u_source"])[window]
    i = np.asarray(rows["i_source"])[window]
    P = np.asarray(rows["P_supply"])[window]
    out = {"supply": {
        "wiring": sup.wiring, "regulation": sup.regulation, "sources": names,
        "source_voltage_peak_V": [float(x) for x in np.abs(u).max(axis=0)] if u.size else None,
        "source_voltage_rms_V": [float(x) for x in _rms(u)] if u.size else None,
        "source_current_peak_A": [float(x) for x in np.abs(i).max(axis=0)] if i.size else None,
        "power_mean_W": float(np.mean(P)) if P.size else None,
        "power_peak_W": float(np.abs(P).max()) if P.size else None,
        "power_rms_W": float(_rms(P)) if P.size else None,
        "voltage_limit_V": float(sup.voltage_limit_V),
    }, "control": None}
    if res.control is not None and "du_control" in rows:
        du = np.asarray(rows["du_control"])[window]
        Pc = np.asarray(rows["P_control"])[window]
        lim = float(sup.voltage_limit_V)
        ctl = dict(res.control)
        ctl.update({
            "control_voltage_peak_V": [float(x) for x in np.abs(du).max(axis=0)] if du.size else None,
            "control_voltage_rms_V": [float(x) for x in _rms(du)] if du.size else None,
            "control_power_peak_W": float(np.abs(Pc).max()) if Pc.size else None,
            "control_power_rms_W": float(_rms(Pc)) if Pc.size else None,
            "control_power_mean_W": float(np.mean(Pc)) if Pc.size else None,
            "voltage_limit_reached": bool(u.size and np.abs(u).max() >= lim * (1 - 1e-9)),
            "time_at_voltage_limit_s": float(np.sum(np.any(np.abs(u) >= lim * (1 - 1e-9), axis=1))
                                             * (np.median(np.diff(rows["t"])) if len(rows["t"]) > 1 else 0.0)),
        })
        out["control"] = ctl
    return out
