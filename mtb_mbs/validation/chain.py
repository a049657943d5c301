"""Part 2 of the validation: the full model against the brake frame model,
the differences switched on one at a time (:func:`chain_steps`,
:func:`run_chain`), post-critical amplitudes and the contact-stiffness
diagnostic.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mtb_mbs.model import core as mc
from mtb_mbs.mbs.reduced_configs import ExudynReduced, config_corners, config_from_reduced
from mtb_mbs.model.params import load_params
from mtb_mbs.reduced import make_model
from mtb_mbs.stability.eigen import eigen_analysis, eigen_of_jacobian
from mtb_mbs.stability.jacobian import system_jacobian
from mtb_mbs.stability.hopf import find_hopf_points, velocity_grid_kmh, velocity_sweep
from mtb_mbs.validation.checks import (Check, KMH, TOL_EIG, TOL_STEADY, match_eigenvalues,
                                       rel_state_difference)


# ------------------------------------------------------------------ part 2
CHAIN_STEPS = ("brake frame model", "+ translations (12 DOF)", "+ distributed contacts",
               "+ motional eddy MMF", "+ exact kinematics", "+ lateral friction")


def chain_steps(params):
    """Exudyn configurations from the brake frame model (x-only friction) to the
    full model, one difference at a time; returns [(label, ReducedConfig, frame model)]."""
    fm = make_model("frame", params, lateral_friction=False)
    one = fm.core                                         # one contact per magnet, linear, x-only
    dist = mc.contacts_from_params(params)
    no_mot = replace(dist, w_motional=np.zeros(dist.n))
    cores = [None, one, replace(one, contacts=no_mot), replace(one, contacts=dist),
             replace(one, contacts=dist, kinematics="exact"),
             replace(one, contacts=dist, kinematics="exact", lateral_friction=True)]
    out = [(CHAIN_STEPS[0], config_from_reduced(fm))]
    for lab, c in zip(CHAIN_STEPS[1:], cores[1:]):
        out.append((lab, config_corners(params, c, name=lab)))
    return out, fm


def _mode_pair(ev, T, shape_q):
    """The oscillatory eigenvalue whose position part best matches (MAC) the
    corner-coordinate shape ``shape_q`` (12,)."""
    n = T.shape[1]
    best, mac_best = None, -1.0
    for k in np.flatnonzero(ev.eigvals.imag > 1e-6):
        vq = T @ ev.eigvecs[:n, k]
        mac = abs(np.vdot(vq, shape_q)) ** 2 / (np.vdot(vq, vq).real * np.vdot(shape_q, shape_q).real)
        if mac > mac_best:
            best, mac_best = k, mac
    return complex(ev.eigvals[best]), float(mac_best)


def _frame_mode_label(ev, T, modes) -> str:
    """The undamped frame mode (magnets attracted, ``derived.attracted_modes``)
    closest (MAC) to the critical pair's corner shape, e.g. '19.1 Hz S-S (MAC 0.93)'."""
    if ev.crit is None:
        return "none"
    vq = T @ ev.eigvecs[:T.shape[1], ev.crit]
    S = np.asarray(modes.shapes, float)
    mac = np.abs(S.T @ vq) ** 2 / (np.sum(S * S, axis=0) * np.vdot(vq, vq).real)
    k = int(np.argmax(mac))
    return f"{modes.freq_hz[k]:.1f} Hz {modes.labels[k]} (MAC {mac[k]:.2f})"


def _tracked_re(e, cfg, fm, v, x0=None):
    """(Re λ, f) of the pair of ``e`` that matches (MAC) the brake frame model's
    critical mode at v."""
    ef = eigen_analysis(fm, v)
    r = eigen_analysis(e, v, x0)
    lam, _ = _mode_pair(r, cfg.T, fm.T @ ef.eigvecs[:4, ef.crit])
    return lam.real, lam.imag / (2 * np.pi)


def _tracked_hopf(e, cfg, fm, sw, tol_kmh: float = 0.01) -> list:
    """Zero crossings of Re λ of the MAC-tracked 28 Hz pair along the sweep
    (Brent refinement): the Hopf points of the frame-model mode itself."""
    from scipy.optimize import brentq

    re = np.array([_tracked_re(e, cfg, fm, v, x0)[0] for v, x0 in zip(sw.v_v, sw.x0)])
    out = []
    for j in range(len(re) - 1):
        a, b = re[j], re[j + 1]
        if np.sign(a) == np.sign(b) or a == 0:
            continue
        g = lambda v: _tracked_re(e, cfg, fm, v)[0]   # noqa: E731
        vh = brentq(g, min(sw.v_v[j], sw.v_v[j + 1]), max(sw.v_v[j], sw.v_v[j + 1]), xtol=0.2 * tol_kmh * KMH)
        out.append({"v_kmh": vh / KMH, "freq_hz": float(_tracked_re(e, cfg, fm, vh)[1]),
                    "kind": "loss" if a < 0 < b else "regain"})
    return out


@dataclass
class ChainResult:
    variant: str
    overrides: dict
    velocities_kmh: list
    rows: list            # per step: dict label, crit [(Re, f)], frame_mode [(Re, f, MAC)], hopf [...]
    sweeps: dict          # label -> (v_kmh, max_real)
    checks: list
    cycle: dict | None = None


def run_chain(overrides: dict, velocities_kmh=(3.0, 10.0, 35.0), grid_kmh=None, label: str = "",
              progress=None) -> ChainResult:
    """Eigen analysis (critical pair, frame-mode pair by MAC against the brake
    frame model's critical mode), Hopf points and max Re λ over the sweep for
    every step of :func:`chain_steps`; the last two steps checked against
    ``MbsModel`` (``mtb_mbs.mbs.linearize.linearize``)."""
    from mtb_mbs.mbs.assembly import Drive, build_model
    from mtb_mbs.mbs.linearize import linearize

    p = load_params(overrides=overrides or None)
    steps, fm = chain_steps(p)
    grid_kmh = velocity_grid_kmh(60.0, 1.0, 24) if grid_kmh is None else np.asarray(grid_kmh)
    from mtb_mbs.model.derived import attracted_modes

    modes = attracted_modes(p)
    shapes = {}
    for vk in velocities_kmh:
        ef = eigen_analysis(fm, vk * KMH)
        shapes[vk] = fm.T @ ef.eigvecs[:4, ef.crit]
    rows, sweeps, checks, exus = [], {}, [], {}
    for lab, cfg in steps:
        e = ExudynReduced(cfg)
        exus[lab] = e
        row = {"step": lab, "crit": [], "frame_mode": []}
        for vk in velocities_kmh:
            r = eigen_analysis(e, vk * KMH)
            row["crit"].append((r.crit_real, r.crit_freq_hz))
            row.setdefault("crit_mode", []).append(_frame_mode_label(r, cfg.T, modes))
            lam, mac = _mode_pair(r, cfg.T, shapes[vk])
            row["frame_mode"].append((lam.real, lam.imag / (2 * np.pi), mac))
        sw = velocity_sweep(e, grid_kmh * KMH)
        row["hopf"] = [h.as_dict() for h in find_hopf_points(e, sw)]
        row["frame_mode_hopf"] = _tracked_hopf(e, cfg, fm, sw)
        row["max_real_sweep"] = float(np.max(sw.max_real))
        sweeps[lab] = (sw.v_kmh, sw.max_real)
        rows.append(row)
        if progress is not None:
            progress.update(1)
    # the chain's end points ARE the full model: measured against MbsModel
    for lat, lab in ((False, CHAIN_STEPS[4]), (True, CHAIN_STEPS[5])):
        pp = load_params(overrides={**(overrides or {}), "friction.lateral": lat})
        mb = build_model(pp, Drive(v0_m_s=10 * KMH))
        e = exus[lab]
        for vk in velocities_kmh:
            lin = linearize(mb, vk * KMH)
            x_e = e.steady_state(vk * KMH)
            ee = eigen_of_jacobian(system_jacobian(e, x_e, vk * KMH), vk * KMH, x_e)
            _, d = match_eigenvalues(lin.eigenvalues, ee.eigvals)
            checks.append(Check(f"chain {label} '{lab}' = MbsModel(friction.lateral={str(lat).lower()}) "
                                f"@ {vk:g} km/h", "eigenvalues (28 states)", d, TOL_EIG,
                                detail=f"MbsModel critical {lin.critical.real:+.3f} 1/s, "
                                       f"{lin.critical_frequency_hz:.2f} Hz"))
            checks.append(Check(f"chain {label} '{lab}' = MbsModel @ {vk:g} km/h", "quasi-steady state",
                                rel_state_difference(x_e, lin.x0, 12), TOL_STEADY))
        if progress is not None:
            progress.update(1)
    return ChainResult(variant=label, overrides=dict(overrides or {}), velocities_kmh=list(velocities_kmh),
                       rows=rows, sweeps=sweeps, checks=checks), steps, fm


def limit_cycle_comparison(overrides: dict, v_kmh: float, t_end_s: float = 12.0, kick_rad: float = 30e-3,
                           step_labels=CHAIN_STEPS) -> dict:
    """Post-critical yaw amplitude of corner 1 (half peak-to-peak of ψ₁ in the
    last second) after the same initial kick: the brake frame model's critical
    mode scaled to ψ₁ = kick_rad, mapped to the corners by q = T β; every step
    simulated with Exudyn DOPRI5 (rtol 1e-8).  Amplitude of the second-to-last
    second reported too (growth/decay indicator: not a converged cycle)."""
    p = load_params(overrides=overrides or None)
    steps, fm = chain_steps(p)
    v = v_kmh * KMH
    ef = eigen_analysis(fm, v)
    vec = ef.eigvecs[:, ef.crit]
    vec = vec / vec[0]
    out = {"v_kmh": v_kmh, "t_end_s": t_end_s, "kick_rad": kick_rad, "steps": {}}
    for lab, cfg in steps:
        if lab not in step_labels:
            continue
        e = ExudynReduced(cfg)
        x0 = e.steady_state(v)
        n = cfg.n
        xi = x0.copy()
        if n == 4:
            xi[:8] += kick_rad * np.real(vec[:8])
        else:
            xi[:12] += kick_rad * (fm.T @ np.real(vec[:4]))
            xi[12:24] += kick_rad * (fm.T @ np.real(vec[4:8]))
        tr = e.simulate(v, t_end_s, xi, solver="DOPRI5", rtol=1e-8, atol=1e-11)
        yaw = tr.X[:, 0] if n == 4 else tr.X[:, 2]
        last = tr.t >= t_end_s - 1.0
        prev = (tr.t >= t_end_s - 2.0) & ~last
        tu = np.linspace(max(0.0, t_end_s - 2.0), t_end_s, 4096, endpoint=False)
        yu = np.interp(tu, tr.t, yaw)
        spec = np.abs(np.fft.rfft((yu - yu.mean()) * np.hanning(tu.size)))
        f_dom = float(np.fft.rfftfreq(tu.size, tu[1] - tu[0])[int(np.argmax(spec))])
        out["steps"][lab] = {"amplitude_last_s_rad": 0.5 * float(np.ptp(yaw[last])),
                             "dominant_frequency_hz": f_dom,
                             "amplitude_previous_s_rad": 0.5 * float(np.ptp(yaw[prev])),
                             "t": tr.t[::5], "yaw": yaw[::5] - (x0[0] if n == 4 else x0[2]),
                             "wall_s": tr.wall_s}
    return out


def contact_stiffness_diagnostic(params) -> dict:
    """Why '+ translations' moves the yaw mode: the magnetic lateral stiffness
    (``model.core.magnetic_lateral_stiffness``) of one fictitious contact at
    ξ_C couples y and ψ (k ξ_C), the distributed symmetric magnet does not
    (Σ k_e ξ_e = 0); both have the same yaw stiffness about the pivot.
    Returns the (y, ψ) blocks and the undamped 12-DOF frequencies with each."""
    import scipy.linalg as sl
    from mtb_mbs.model.derived import frame_matrices

    fm = make_model("frame", params, lateral_friction=False)
    mats = frame_matrices(params)
    out = {}
    for lab, core in (("one contact", fm.core),
                      ("distributed", replace(fm.core, contacts=mc.contacts_from_params(params)))):
        phi = mc.steady_flux(core, np.zeros((4, 3)), 1e-9, float(params.supply.u_B_V))
        K = mc.magnetic_lateral_stiffness(core, phi)
        w2 = sl.eigh(mats.K_f + mats.K_pad + K, mats.M, eigvals_only=True)
        out[lab] = {"k_yy_N_m": float(K[1, 1]), "k_ypsi_N_rad": float(K[1, 2]), "k_psipsi_Nm_rad": float(K[2, 2]),
                    "freq_hz": (np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi))[:6].tolist()}
    return out
