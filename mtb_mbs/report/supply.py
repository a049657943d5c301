"""The supply side of a run: source voltages, currents and the electric power the coils draw, and with
active control (scenario [control], ``mbs.full_control``) the controller's voltage offsets and power —
the summary block and the plot ``supply.png``.

P_supply = Σ_s u_s I_s is the electric power delivered by the sources to the coils and their wiring;
P_control = Σ_s Δu_s I_s the share of the controller's voltage offsets. Peak = max |·| and RMS are
taken over the supply-on window (the same analysis window as the oscillation measures); the RMS of
Δu and of P_control − mean measure the alternating part the chopper must supply.
"""
from __future__ import annotations

from pathlib import Path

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


def write_supply_plot(outdir: Path, rows: dict, summary: dict, title: str) -> Path | None:
    """supply.png: source voltages (and the limit), the controller's offsets, the supply power over time,
    with the vehicle velocity on a second axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if "u_source" not in rows:
        return None
    t = rows["t"]
    sup = summary.get("supply") or {}
    names = sup.get("sources") or [str(j + 1) for j in range(rows["u_source"].shape[1])]
    ctl = summary.get("control")
    n = 3 if ctl else 2
    fig, ax = plt.subplots(n, 1, figsize=(9, 2.4 * n + 0.6), sharex=True)
    for j, nm in enumerate(names):
        ax[0].plot(t, rows["u_source"][:, j], lw=0.8, label=f"u_{nm}")
    lim = sup.get("voltage_limit_V")
    if lim and (ctl or sup.get("regulation") == "current"):
        for s in (1, -1):
            ax[0].axhline(s * lim, color="r", lw=0.8, ls="--")
        ax[0].text(t[0], lim, " voltage limit", color="r", va="bottom", fontsize=8)
    ax[0].set_ylabel("source voltage [V]")
    ax[0].legend(fontsize=7, ncol=4, loc="lower left")
    ax[0].grid(True)
    a2 = ax[0].twinx()
    a2.plot(t, rows["v_v"] * 3.6, "k:", lw=0.8)
    a2.set_ylabel("v_v [km/h]")
    k = 1
    if ctl:
        for j, nm in enumerate(names):
            ax[1].plot(t, rows["du_control"][:, j], lw=0.6, label=f"Δu_{nm}")
        ax[1].set_ylabel("control offset Δu [V]")
        ax[1].legend(fontsize=7, ncol=4, loc="lower left")
        ax[1].grid(True)
        k = 2
    ax[k].plot(t, rows["P_supply"] / 1e3, "b", lw=0.8, label="P_supply = Σ u_s I_s")
    if ctl:
        ax[k].plot(t, rows["P_control"] / 1e3, "r", lw=0.6, label="P_control = Σ Δu_s I_s")
    ax[k].set_ylabel("power [kW]")
    ax[k].set_xlabel("t [s]")
    ax[k].legend(fontsize=7, loc="lower left")
    ax[k].grid(True)
    import textwrap
    head = f"{title} — supply {sup.get('wiring')}, {sup.get('regulation')}"
    if ctl:
        head += (f"; control {ctl['strategy']} ({ctl['form']}), k = {ctl['gain_Wb_per_rad']:.3g} Wb/rad, "
                 f"peak |Δu| {max(ctl['control_voltage_peak_V']):.3g} V, RMS P_control "
                 f"{ctl['control_power_rms_W']:.3g} W")
    fig.suptitle("\n".join(textwrap.wrap(head, 130)), fontsize=8)
    fig.tight_layout()
    path = Path(outdir) / "supply.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
