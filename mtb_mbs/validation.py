"""Validation of the Exudyn model against the reduced models (issue 5, MODEL §5-7).

Part 1 — exactness: every reduced model (minimal, brake frame, corner; MODEL §6)
is assembled as a reduced configuration of the Exudyn model
(``mtb_mbs.mbs.reduced_configs``) and compared with its own numpy implementation:
quasi-steady states, eigenvalues of the full Jacobian incl. flux states
(central differences of the assembled Exudyn RHS), Hopf velocities and
frequencies (same sweep, Brent refinement), time histories over 1 s from the
same perturbation (Exudyn DOPRI5 / ODE23 vs scipy ``solve_ivp`` DOP853).

Part 2 — full vs reduced: the full 12-DOF model (distributed contacts, motional
eddy MMF, exact kinematics, lateral friction; ``mtb_mbs.mbs.assembly``) against
the brake frame model, with the differences switched on one at a time
(:func:`chain_steps`): every step is an Exudyn assembly; the last two are
checked against ``mtb_mbs.mbs.assembly.MbsModel`` (``mtb_mbs.mbs.linearize``).

Variants with Hopf points (the reference brake is stable everywhere,
docs/model_reduced.md §4): minimal ζ = 0.2 %; brake frame and corner model
without lateral friction at ζ = 0.3 % / 0.2 %.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment

from mtb_mbs.model import core as mc
from mtb_mbs.mbs.reduced_configs import ExudynReduced, config_corners, config_from_reduced
from mtb_mbs.model.params import load_params
from mtb_mbs.reduced import make_model
from mtb_mbs.stability.eigen import eigen_analysis, eigen_of_jacobian
from mtb_mbs.stability.jacobian import system_jacobian
from mtb_mbs.stability.hopf import find_hopf_points, velocity_grid_kmh, velocity_sweep

KMH = 1.0 / 3.6

TOL_STEADY = 1e-6        # relative
TOL_EIG = 1e-4           # relative
TOL_HOPF_KMH = 0.1
TOL_FREQ_REL = 1e-3      # critical frequency at the Hopf points, relative
TOL_TIME = 1e-4          # relative L2


@dataclass
class Check:
    """One measured difference against its tolerance."""
    case: str
    quantity: str
    measured: float
    tolerance: float
    unit: str = "rel"
    detail: str = ""

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.measured) and self.measured <= self.tolerance)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["passed"] = self.passed
        return d


@dataclass(frozen=True)
class Variant:
    """A reduced model with parameter overrides and model options."""
    model: str
    label: str
    overrides: tuple = ()
    options: tuple = ()

    def params(self):
        return load_params(overrides=dict(self.overrides) or None)

    def build(self):
        return make_model(self.model, self.params(), **dict(self.options))

    @property
    def name(self) -> str:
        return f"{self.model} {self.label}"


ZETA = "damping.modal_damping_ratio"
VARIANTS = (
    Variant("minimal", "reference"),
    Variant("minimal", "steep2", (("friction.characteristic", "steep2"),)),
    Variant("frame", "reference"),
    Variant("frame", "no lateral friction", options=(("lateral_friction", False),)),
    Variant("corner", "reference"),
    Variant("corner", "steep2", (("friction.characteristic", "steep2"),)),
)
HOPF_VARIANTS = (
    Variant("minimal", "zeta 0.2 %", ((ZETA, 0.002),)),
    Variant("frame", "no lateral friction, zeta 0.3 %", ((ZETA, 0.003),), (("lateral_friction", False),)),
    Variant("corner", "no lateral friction, zeta 0.2 %", ((ZETA, 0.002),), (("lateral_friction", False),)),
)


# ------------------------------------------------------------------ measures
def rel_state_difference(x_a, x_b, n_mech: int, x_ref=None) -> float:
    """max over the groups (positions+velocities, fluxes) of ‖a − b‖/‖b − x_ref‖
    (x_ref = 0: states; x_ref = steady state: trajectories)."""
    a, b = np.atleast_2d(x_a), np.atleast_2d(x_b)
    r = np.zeros(b.shape[1]) if x_ref is None else np.asarray(x_ref)
    out = 0.0
    for sl in (slice(0, 2 * n_mech), slice(2 * n_mech, None)):
        den = np.linalg.norm(b[:, sl] - r[sl])
        out = max(out, float(np.linalg.norm(a[:, sl] - b[:, sl]) / max(den, 1e-300)))
    return out


def match_eigenvalues(lam_a, lam_b):
    """Pair the two spectra (min-cost assignment on |λ_a − λ_b|); returns
    (pairs (n, 2) complex, max relative difference |Δλ|/max(|λ|, 1 1/s))."""
    lam_a, lam_b = np.asarray(lam_a), np.asarray(lam_b)
    C = np.abs(lam_a[:, None] - lam_b[None, :])
    i, j = linear_sum_assignment(C)
    d = C[i, j] / np.maximum(np.abs(lam_a[i]), 1.0)
    return np.column_stack([lam_a[i], lam_b[j]]), float(d.max())


def dense_reference(system, v_v, x_init, t_end_s, rtol=1e-10):
    """scipy solve_ivp DOP853 (dense output) on the reduced model's own rhs."""
    atol = 1e-3 * rtol * np.asarray(system.x_scale, float)
    sol = solve_ivp(lambda t, x: system.rhs(t, x, v_v), (0.0, t_end_s), x_init, method="DOP853",
                    rtol=rtol, atol=atol, dense_output=True)
    if not sol.success:
        raise RuntimeError(f"scipy reference failed: {sol.message}")
    return sol


# ------------------------------------------------------------------ part 1
@dataclass
class CaseData:
    """Plot data of one reduced-model comparison."""
    name: str
    eig: dict = field(default_factory=dict)       # v_kmh -> (λ_reduced, λ_exudyn)
    sweep: dict | None = None                     # v_kmh, max_real_reduced, max_real_exudyn
    hopf: dict | None = None
    time: dict = field(default_factory=dict)      # label -> (t, x_reduced, x_exudyn)


def compare_point(variant: Variant, velocities_kmh, model=None, exu_model=None):
    """Quasi-steady states and eigenvalues at each velocity."""
    m = variant.build() if model is None else model
    e = ExudynReduced(config_from_reduced(m)) if exu_model is None else exu_model
    checks, data = [], CaseData(variant.name)
    for vk in velocities_kmh:
        v = vk * KMH
        x_r = m.steady_state(v)
        x_e = e.steady_state(v)
        checks.append(Check(f"{variant.name} @ {vk:g} km/h", "quasi-steady state",
                            rel_state_difference(x_e, x_r, m.n_mech), TOL_STEADY))
        er = eigen_analysis(m, v, x_r)
        ee = eigen_of_jacobian(system_jacobian(e, x_e, v), v, x_e)
        pairs, d = match_eigenvalues(er.eigvals, ee.eigvals)
        checks.append(Check(f"{variant.name} @ {vk:g} km/h", "eigenvalues (all, incl. flux)", d, TOL_EIG,
                            detail=f"critical pair Re {er.crit_real:+.4f} 1/s, {er.crit_freq_hz:.3f} Hz"))
        data.eig[float(vk)] = (er.eigvals, ee.eigvals)
    return checks, data


def compare_hopf(variant: Variant, grid_kmh, model=None, data: CaseData | None = None):
    """Hopf points of both implementations from the same sweep."""
    m = variant.build() if model is None else model
    e = ExudynReduced(config_from_reduced(m))
    v = np.asarray(grid_kmh) * KMH
    sw_r = velocity_sweep(m, v)
    sw_e = velocity_sweep(e, v)
    h_r = find_hopf_points(m, sw_r)
    h_e = find_hopf_points(e, sw_e)
    case = f"{variant.name} (sweep {grid_kmh[0]:g}->{grid_kmh[-1]:g} km/h, {len(grid_kmh)} pts)"
    checks = [Check(case, "number of Hopf points", float(abs(len(h_r) - len(h_e))), 0.0, "count",
                    f"reduced {len(h_r)}, Exudyn {len(h_e)}")]
    if not h_r:
        checks.append(Check(case, "Hopf points exist", 1.0, 0.0, "count", "variant has no Hopf point"))
    for a, b in zip(h_r, h_e):
        checks.append(Check(case, f"Hopf velocity ({a.kind})", abs(a.v_kmh - b.v_kmh), TOL_HOPF_KMH, "km/h",
                            f"reduced {a.v_kmh:.3f}, Exudyn {b.v_kmh:.3f} km/h"))
        checks.append(Check(case, f"critical frequency at Hopf ({a.kind})", abs(a.freq_hz - b.freq_hz) / a.freq_hz,
                            TOL_FREQ_REL, "rel", f"reduced {a.freq_hz:.4f}, Exudyn {b.freq_hz:.4f} Hz"))
    checks.append(Check(case, "max Re λ along the sweep",
                        float(np.max(np.abs(sw_r.max_real - sw_e.max_real) / np.maximum(np.abs(sw_r.max_real), 1.0))),
                        TOL_EIG))
    if data is not None:
        data.sweep = {"v_kmh": sw_r.v_kmh, "reduced": sw_r.max_real, "exudyn": sw_e.max_real}
        data.hopf = {"reduced": [h.as_dict() for h in h_r], "exudyn": [h.as_dict() for h in h_e]}
    return checks


def compare_time(variant: Variant, v_kmh: float, solvers=(("DOPRI5", 1e-10),), t_end_s: float = 1.0,
                 model=None, data: CaseData | None = None):
    """Time histories from x0 + 1 mrad (first yaw coordinate): Exudyn solver(s)
    vs scipy DOP853 (rtol 1e-10), relative L2 difference of the deviation from x0."""
    m = variant.build() if model is None else model
    e = ExudynReduced(config_from_reduced(m))
    v = v_kmh * KMH
    x0 = m.steady_state(v)
    xi = x0.copy()
    xi[0] += 1e-3
    ref = dense_reference(m, v, xi, t_end_s)
    checks = []
    for solver, rtol in solvers:
        tr = e.simulate(v, t_end_s, xi, solver=solver, rtol=rtol, atol=1e-2 * rtol)
        Xr = ref.sol(tr.t).T
        d = rel_state_difference(tr.X, Xr, m.n_mech, x0)
        checks.append(Check(f"{variant.name} @ {v_kmh:g} km/h, {t_end_s:g} s", f"time history {solver} rtol {rtol:g}",
                            d, TOL_TIME, detail=f"{tr.n_steps} steps, {tr.wall_s:.1f} s wall"))
        if data is not None:
            data.time[f"{v_kmh:g} km/h {solver}"] = (tr.t, Xr, tr.X, x0)
    return checks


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


# ------------------------------------------------------------------ driver
@dataclass
class ValidationReport:
    checks: list
    cases: list
    chains: list
    cycle: dict | None
    quick: bool
    wall_s: float
    diagnostic: dict | None = None

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def as_dict(self) -> dict:
        return {"passed": self.passed, "quick": self.quick, "wall_s": self.wall_s,
                "checks": [c.as_dict() for c in self.checks],
                "chains": [_chain_dict(c) for c in self.chains],
                "contact_stiffness_diagnostic": self.diagnostic,
                "limit_cycle": None if self.cycle is None else {
                    "v_kmh": self.cycle["v_kmh"], "t_end_s": self.cycle["t_end_s"],
                    "kick_rad": self.cycle["kick_rad"], "overrides": self.cycle.get("overrides"),
                    "steps": {k: {kk: vv for kk, vv in v.items() if kk not in ("t", "yaw")}
                              for k, v in self.cycle["steps"].items()}}}


def _chain_dict(c: ChainResult) -> dict:
    return {"variant": c.variant, "overrides": c.overrides, "velocities_kmh": c.velocities_kmh,
            "rows": c.rows}


CHAIN_VARIANTS = (
    ("reference", {}),
    ("zeta 0.3 %", {ZETA: 0.003}),
)


def run_validation(quick: bool = False, progress: bool = True, cycle: bool | None = None) -> ValidationReport:
    """All comparisons; ``quick``: fewer velocities/variants, DOPRI5 only, no limit cycle."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    vel = (10.0, 40.0) if quick else (3.0, 10.0, 15.0, 40.0, 100.0)
    variants = [v for v in VARIANTS if v.label == "reference"] if quick else list(VARIANTS)
    grid = velocity_grid_kmh(60.0, 1.0, 24 if quick else 60)
    solvers = (("DOPRI5", 1e-10),) if quick else (("DOPRI5", 1e-10), ("ODE23", 1e-8))
    t_v = (10.0,) if quick else (10.0, 40.0)
    chains = CHAIN_VARIANTS[1:] if quick else CHAIN_VARIANTS
    cycle = (not quick) if cycle is None else cycle
    n_tasks = len(variants) + 2 * len(HOPF_VARIANTS) + len(chains) * (len(CHAIN_STEPS) + 2) + int(cycle)
    bar = tqdm(total=n_tasks, desc="validate", disable=not progress, leave=False)
    checks, cases = [], []
    for var in variants:
        bar.set_postfix_str(var.name)
        c, d = compare_point(var, vel)
        checks += c
        cases.append(d)
        bar.update(1)
    for var in HOPF_VARIANTS:
        bar.set_postfix_str(var.name)
        m = var.build()
        c, d = compare_point(var, vel, model=m)
        checks += c
        checks += compare_hopf(var, grid, model=m, data=d)
        bar.update(1)
        for vk in t_v:
            checks += compare_time(var, vk, solvers, model=m, data=d)
        cases.append(d)
        bar.update(1)
    chain_results = []
    for lab, ov in chains:
        bar.set_postfix_str(f"chain {lab}")
        res, _, _ = run_chain(ov, grid_kmh=grid, label=lab, progress=bar)
        checks += res.checks
        chain_results.append(res)
    cyc = None
    if cycle:
        bar.set_postfix_str("limit cycle")
        ov = {ZETA: 0.003}
        cyc = limit_cycle_comparison(ov, 10.0)
        cyc["overrides"] = ov
        bar.update(1)
    bar.close()
    diag = contact_stiffness_diagnostic(load_params())
    return ValidationReport(checks=checks, cases=cases, chains=chain_results, cycle=cyc, quick=quick,
                            wall_s=time.perf_counter() - t0, diagnostic=diag)


# ------------------------------------------------------------------ output
def format_table(checks) -> str:
    w = max(len(c.case) for c in checks)
    q = max(len(c.quantity) for c in checks)
    lines = [f"{'case':<{w}}  {'quantity':<{q}}  {'measured':>10}  {'tolerance':>9}  unit   result"]
    for c in checks:
        lines.append(f"{c.case:<{w}}  {c.quantity:<{q}}  {c.measured:10.3g}  {c.tolerance:9.3g}  "
                     f"{c.unit:<5}  {'pass' if c.passed else 'FAIL'}" + (f"  ({c.detail})" if c.detail else ""))
    return "\n".join(lines)


def format_chain(c: ChainResult) -> str:
    vs = c.velocities_kmh
    head = ("| step | " + " | ".join(f"28 Hz mode @ {v:g} km/h: Re λ [1/s], f [Hz]" for v in vs)
            + " | critical pair @ " + ", ".join(f"{v:g}" for v in vs) + " km/h [nearest undamped frame mode]"
            + " | Hopf points of the 28 Hz mode [km/h] | Hopf points, any mode [km/h]"
            + " | max Re λ over the sweep [1/s] |")
    lines = [head, "|" + "---|" * (len(vs) + 5)]
    for r in c.rows:
        fmode = " | ".join(f"{re:+.3f}, {f:.2f} (MAC {mac:.2f})" for re, f, mac in r["frame_mode"])
        crit = "; ".join(f"{re:+.3f} @ {f:.1f} Hz [{lab}]" for (re, f), lab in zip(r["crit"], r["crit_mode"]))
        hopf = ", ".join(f"{h['v_kmh']:.2f} ({h['kind']}, {h['freq_hz']:.1f} Hz)" for h in r["hopf"]) or "none"
        h28 = ", ".join(f"{h['v_kmh']:.2f} ({h['kind']}, {h['freq_hz']:.1f} Hz)" for h in r["frame_mode_hopf"]) or "none"
        lines.append(f"| {r['step']} | {fmode} | {crit} | {h28} | {hopf} | {r['max_real_sweep']:+.3f} |")
    return "\n".join(lines)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _save_fig(fig, path: Path) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    _atomic_write_bytes(path, buf.getvalue())


def write_report(rep: ValidationReport, outdir) -> Path:
    """report.md, validation.json and PNG overlays in ``outdir`` (atomic writes)."""
    from matplotlib.figure import Figure

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    figs = []
    for d in rep.cases:
        slug = d.name.replace(" ", "_").replace("%", "pct").replace(",", "").replace(".", "p")
        if d.time:
            fig = Figure(figsize=(9, 3.2 * len(d.time)))
            for k, (lab, (t, Xr, Xe, x0)) in enumerate(d.time.items()):
                ax = fig.add_subplot(len(d.time), 2, 2 * k + 1)
                ax.plot(t, (Xr[:, 0] - x0[0]) * 1e3, "k-", lw=1.5, label="reduced (scipy DOP853)")
                ax.plot(t, (Xe[:, 0] - x0[0]) * 1e3, "r--", lw=1, label="Exudyn")
                ax.set_xlabel("t [s]"); ax.set_ylabel("Δ first yaw coordinate [mrad]"); ax.set_title(lab)
                ax.legend(fontsize=7)
                ax = fig.add_subplot(len(d.time), 2, 2 * k + 2)
                ax.semilogy(t, np.abs(Xe[:, 0] - Xr[:, 0]) + 1e-18, "b-", lw=0.8)
                ax.set_xlabel("t [s]"); ax.set_ylabel("|difference| [rad]")
            fig.tight_layout()
            name = f"time_{slug}.png"
            _save_fig(fig, out / name)
            figs.append((f"Time histories, {d.name}", name))
        if d.eig:
            fig = Figure(figsize=(6, 4.5))
            ax = fig.add_subplot(1, 1, 1)
            for k, (vk, (lr, le)) in enumerate(sorted(d.eig.items())):
                ax.plot(lr.real, lr.imag / (2 * np.pi), "o", mfc="none", ms=8, color=f"C{k}", label=f"reduced {vk:g} km/h")
                ax.plot(le.real, le.imag / (2 * np.pi), "x", ms=6, color=f"C{k}", label=f"Exudyn {vk:g} km/h")
            ax.set_xscale("symlog", linthresh=1.0)
            ax.set_xlabel("Re λ [1/s]"); ax.set_ylabel("Im λ / 2π [Hz]"); ax.set_title(d.name)
            ax.legend(fontsize=6, ncol=2)
            fig.tight_layout()
            name = f"eig_{slug}.png"
            _save_fig(fig, out / name)
            figs.append((f"Eigenvalues, {d.name}", name))
        if d.sweep:
            fig = Figure(figsize=(6, 3.5))
            ax = fig.add_subplot(1, 1, 1)
            ax.plot(d.sweep["v_kmh"], d.sweep["reduced"], "k-", lw=2, label="reduced")
            ax.plot(d.sweep["v_kmh"], d.sweep["exudyn"], "r--", label="Exudyn")
            ax.axhline(0, color="grey", lw=0.5)
            ax.set_xlabel("v [km/h]"); ax.set_ylabel("max Re λ [1/s]"); ax.set_title(d.name); ax.legend()
            fig.tight_layout()
            name = f"sweep_{slug}.png"
            _save_fig(fig, out / name)
            figs.append((f"max Re λ over velocity, {d.name}", name))
    for c in rep.chains:
        fig = Figure(figsize=(7, 4))
        ax = fig.add_subplot(1, 1, 1)
        for k, (lab, (vk, mr)) in enumerate(c.sweeps.items()):
            ax.plot(vk, mr, "-", color=f"C{k}", lw=2.5 if k in (0, len(c.sweeps) - 1) else 1, label=lab)
        ax.axhline(0, color="grey", lw=0.5)
        ax.set_yscale("symlog", linthresh=0.1)
        ax.set_xlabel("v [km/h]"); ax.set_ylabel("max Re λ [1/s]")
        ax.set_title(f"brake frame model → full model ({c.variant})"); ax.legend(fontsize=7)
        fig.tight_layout()
        name = f"chain_{c.variant.replace(' ', '_').replace('%', 'pct').replace('.', 'p')}.png"
        _save_fig(fig, out / name)
        figs.append((f"max Re λ over velocity, brake frame model → full model, {c.variant}", name))
    if rep.cycle:
        fig = Figure(figsize=(8, 3.5))
        ax = fig.add_subplot(1, 1, 1)
        for lab, s in rep.cycle["steps"].items():
            t, y = np.asarray(s["t"]), np.asarray(s["yaw"])
            edges = np.arange(0.0, t[-1] + 1e-9, 0.1)
            env = [0.5 * np.ptp(y[(t >= a) & (t < a + 0.1)]) if np.any((t >= a) & (t < a + 0.1)) else np.nan
                   for a in edges]
            ax.plot(edges + 0.05, np.asarray(env) * 1e3, lw=1.5, label=lab)
        ax.set_xlabel("t [s]"); ax.set_ylabel("yaw amplitude of corner 1 per 0.1 s [mrad]")
        ax.set_title(f"post-critical motion at {rep.cycle['v_kmh']:g} km/h"); ax.legend(fontsize=7)
        fig.tight_layout()
        _save_fig(fig, out / "limit_cycle.png")
        figs.append(("Post-critical yaw of corner 1", "limit_cycle.png"))
    md = [render_markdown(rep), "", "## Figures", ""]
    md += [f"### {title}\n\n![{title}]({name})\n" for title, name in figs]
    _atomic_write_bytes(out / "report.md", "\n".join(md).encode())
    _atomic_write_bytes(out / "validation.json", json.dumps(rep.as_dict(), indent=2, default=_json).encode())
    return out / "report.md"


def _json(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, complex):
        return [o.real, o.imag]
    raise TypeError(type(o))


def render_markdown(rep: ValidationReport) -> str:
    n_fail = sum(not c.passed for c in rep.checks)
    L = ["# Validation of the Exudyn model against the reduced models", "",
         f"`mtb-mbs validate{' --quick' if rep.quick else ''}`: {len(rep.checks)} checks, "
         f"{n_fail} failed, {rep.wall_s:.0f} s wall.", "",
         "Part 1 — each reduced model (minimal, brake frame, corner) assembled as a reduced "
         "configuration of the Exudyn model (`mtb_mbs.mbs.reduced_configs`: one NodeGenericODE2 with "
         "the yaw coordinates, one ObjectGenericODE2 with the reduced model's own inertia, stiffness "
         "and damping, one vectorized force user function Tᵀ Q from `model.core.evaluate`, the fluxes "
         "in one ObjectGenericODE1) against the model's numpy right-hand side. Eigenvalues: central "
         "differences of the assembled Exudyn RHS (incl. flux states). Time histories: Exudyn "
         "DOPRI5/ODE23 vs scipy DOP853 (rtol 1e-10) from x0 + 1 mrad, relative L2 norm of the "
         "difference over the deviation from x0 (mechanical states and fluxes separately, worst shown).",
         "",
         "Hopf comparisons use stated variants (the reference brake is stable everywhere, "
         "docs/model_reduced.md §4): " + "; ".join(v.name for v in HOPF_VARIANTS) + ".", "",
         "| case | quantity | measured | tolerance | unit | result | detail |", "|---|---|---|---|---|---|---|"]
    for c in rep.checks:
        L.append(f"| {c.case} | {c.quantity} | {c.measured:.3g} | {c.tolerance:.3g} | {c.unit} | "
                 f"{'pass' if c.passed else '**FAIL**'} | {c.detail} |")
    L += ["", "## Part 2 — full model vs brake frame model, one difference at a time", "",
          "Steps (each an Exudyn assembly; the last two are checked against `MbsModel` above): "
          "brake frame model (yaw about the pivots, one contact per magnet, x-only friction) → "
          "+ translations (12 corner coordinates, M, K_f + K_pad, b K_f + D_pad) → + distributed "
          "contacts (5 elements per magnet, no motional eddy MMF) → + motional eddy MMF → + exact "
          "kinematics (= full model with friction.lateral = false) → + lateral friction (= full model). "
          "'28 Hz mode': the eigenvalue whose corner shape best matches (MAC) the brake frame model's "
          "critical mode at that velocity.", ""]
    for c in rep.chains:
        L += [f"### {c.variant} (overrides {c.overrides or 'none'})", "", format_chain(c), ""]
    if rep.diagnostic:
        L += ["### Magnetic lateral stiffness of the contact models (reference, v → 0)", "",
              "| contact model | k_yy [N/m] | k_yψ [N/rad] | k_ψψ [N m/rad] | undamped 12-DOF frequencies [Hz] |",
              "|---|---|---|---|---|"]
        for lab, d in rep.diagnostic.items():
            L.append(f"| {lab} | {d['k_yy_N_m']:.4g} | {d['k_ypsi_N_rad']:.4g} | {d['k_psipsi_Nm_rad']:.4g} | "
                     + ", ".join(f"{f:.2f}" for f in d["freq_hz"]) + " |")
        L.append("")
    if rep.cycle:
        cy = rep.cycle
        L += [f"### Post-critical amplitude at {cy['v_kmh']:g} km/h ({cy.get('overrides')}, lateral friction off)", "",
              f"Same initial kick (brake frame critical mode, ψ₁ = {cy['kick_rad'] * 1e3:g} mrad), "
              f"Exudyn DOPRI5 over {cy['t_end_s']:g} s; yaw amplitude of corner 1 (half peak-to-peak); "
              "dominant frequency from the spectrum of the last 2 s (0.5 Hz resolution).", "",
              "| step | amplitude, last second [mrad] | amplitude, second before [mrad] | dominant frequency, last 2 s [Hz] |",
              "|---|---|---|---|"]
        for lab, s in cy["steps"].items():
            f_dom = f"{s['dominant_frequency_hz']:.1f}" if s["amplitude_last_s_rad"] > 1e-6 else "n/a (decayed)"
            L.append(f"| {lab} | {s['amplitude_last_s_rad'] * 1e3:.3f} | {s['amplitude_previous_s_rad'] * 1e3:.3f} | "
                     f"{f_dom} |")
        L.append("")
    return "\n".join(L)
