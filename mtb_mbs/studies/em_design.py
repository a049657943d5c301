"""Measures of the electromagnetic mechanisms per design variant (issue 11; docs/model.md §7), for the full
model and the brake frame model: the critical (corner-yaw) mode's flux per magnet — amplitude ratio φ̂/α̂ and
the lag η of the flux behind the mode's yaw velocity about its pivot (thesis Eq. 5: the EM coupling's energy
input ∝ cos η; η = 90° in phase with the motion, no work) — and the energy input per period split by
mechanism at an amplitude of 1 mrad, plus the Hopf points of the mode over velocity.

The full model's α_k is ``mbs.full_control.velocity_map`` (the contacts' mean longitudinal velocity as a yaw
rate about the corner-yaw mode's pivot, ṽ_k = −ℓ_k α̇_k); the brake frame model's α_k = −sign(η_P,k) β_k, the
same convention for its yaw β about the pivot (x = η_P β). The mode is harmonic as in Eq. 5 (velocities
iω·positions).
"""
from __future__ import annotations

import numpy as np

KMH = 1.0 / 3.6


def _wrap(deg):
    return (np.asarray(deg, float) + 180.0) % 360.0 - 180.0


def full_mode_measures(params, v_kmh: float) -> dict:
    """Corner-yaw mode of the full model at v_kmh: λ, per-magnet φ̂/α̂ and η, energy split (1 mrad of ψ_1)."""
    from mtb_mbs.mbs.full_control import mode_flux
    from mtb_mbs.mbs.full_system import FullSystem
    from mtb_mbs.stability.eigen import eigen_of_jacobian
    from mtb_mbs.stability.energy import energy_linear_mode

    fs = FullSystem(params)
    v = v_kmh * KMH
    x0 = fs.steady_state(v)
    A = fs.jacobian(x0, v)
    e = fs.mode_eigen(eigen_of_jacobian(A, v, x0))
    if e is None:
        return {"v_kmh": v_kmh, "mode": None}
    lam = e.eigvals[e.crit]
    ratio, phase, _ = mode_flux(fs, A, v, x0)
    en = energy_linear_mode(fs, v, e, coord=2)
    return {"v_kmh": v_kmh, "mode": "corner yaw", "re_per_s": float(lam.real), "freq_hz": float(lam.imag / (2 * np.pi)),
            "flux_ratio_Wb_per_rad": ratio.tolist(), "eta_deg": _wrap(-phase).tolist(),
            "energy_J": {k: float(x) for k, x in en.terms.items()}, "energy_total_J": float(en.total),
            "n_state": int(fs.n_state)}


def frame_mode_measures(params, v_kmh: float) -> dict:
    """The same for the brake frame model (its critical pair: the tuned frame mode; 1 mrad of β_1)."""
    from mtb_mbs.reduced import make_model
    from mtb_mbs.stability.eigen import eigen_of_jacobian
    from mtb_mbs.stability.energy import energy_linear_mode
    from mtb_mbs.stability.jacobian import system_jacobian

    m = make_model("frame", params)
    v = v_kmh * KMH
    x0 = m.steady_state(v)
    e = eigen_of_jacobian(system_jacobian(m, x0, v), v, x0)
    if e.crit is None:
        return {"v_kmh": v_kmh, "mode": None}
    lam = e.eigvals[e.crit]
    w = float(lam.imag)
    xh = e.eigvecs[:, e.crit]
    s = -np.sign(m.mode.pivots[:, 1])
    alpha = s * xh[0:4]
    phi = xh[8:12]
    en = energy_linear_mode(m, v, e, coord=0)
    return {"v_kmh": v_kmh, "mode": m.mode_name_of(xh), "re_per_s": float(lam.real), "freq_hz": w / (2 * np.pi),
            "flux_ratio_Wb_per_rad": np.abs(phi / alpha).tolist(),
            "eta_deg": _wrap(-np.degrees(np.angle(phi / (1j * w * alpha)))).tolist(),
            "energy_J": {k: float(x) for k, x in en.terms.items()}, "energy_total_J": float(en.total),
            "n_state": int(m.n_state)}


def full_hopf(params, v_kmh) -> dict:
    """Re λ of the corner-yaw mode (tracked by shape, ``studies.runner.corner_yaw_track``) over the
    velocities v_kmh (descending) and its sign changes (the study engine's linear interpolation):
    {"v_kmh", "re_per_s", "hopf_kmh" [(v, "loss"|"regain")], "max_re_per_s"}."""
    from mtb_mbs.mbs.full_system import FullSystem
    from mtb_mbs.stability import velocity_sweep
    from mtb_mbs.studies.runner import _interp_hopf, corner_yaw_track

    fs = FullSystem(params)
    v_kmh = np.asarray(v_kmh, float)
    v = v_kmh * KMH
    sw = velocity_sweep(fs, v)
    re, fr = corner_yaw_track(fs, v, sw.x0)
    hopf = [(h["v_kmh"], h["kind"]) for h in _interp_hopf(v_kmh, re, fr)]
    return {"v_kmh": v_kmh.tolist(), "re_per_s": re.tolist(), "hopf_kmh": hopf,
            "max_re_per_s": float(np.nanmax(re))}
