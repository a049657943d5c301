"""Active voltage control of the full frame (thesis §3.4, Eq. 6–8; MODEL §8): the gains from the full
model's linearization, scheduled over velocity; closed-loop eigenvalues and the gain window.

Inputs: the source voltages of the wiring (``supply.wiring``), u_s = u_B + Δu_s — per branch for the
two series-branch wirings (14/23, 13/24), the one supply of the parallel wiring, per magnet for
individual supplies (``electromagnetics.circuit``); Δu = −K Δx. Linearized flux rows at the
quasi-steady state x0(v_v) (``FullModel``, exact):

    Δφ̇ = A_φq Δq + A_φq̇ Δq̇ + A_φφ Δφ + B_φ Δu,      Δq̈ = A_q̈x Δx.

The strategies demand a flux per magnet k in terms of the contacts' mean longitudinal velocity
ṽ_k = Σ_e c_ke Δu̇_x,ke (c_ke = F_N0,ke/Σ_e F_N0,ke: the velocity the friction force does work
against), written as a yaw rate α̇_k about the pivot P_k of the corner-yaw frame mode with the
thesis's sign, ṽ_k = −ℓ_k α̇_k, ℓ_k = |η_P,k − η̄_k| (``geometry.modal.mode_pivots``): α̇ = D_m Δq̇:

* "anti-phase" (η_d = π, gain k = φ̂/α̂ > 0): Δφ_d = −(k/ω) α̇, ω the open-loop angular frequency of
  the corner-yaw mode — the normal force in phase with the contacts' forward velocity, so that the
  friction force does negative work;
* "constant-force": k = 0, Δφ_d = 0 — the flux response to the motion cancelled.

Two forms of the law (``form``):

* "harmonic" — thesis Eq. 8 generalized: for harmonic motion (Δq̈ = −ω² Δq) Δφ = Δφ_d solves the flux
  rows if B_φ K_q = A_φq − kω D_m and B_φ K_q̇ = A_φq̇ − (k/ω) A_φφ D_m, K_φ = 0 (the quarter model's
  D_m = 1, A_φq = −∂C_φ/∂α, A_φφ = −∂C_φ/∂φ, B_φ = C_u gives Eq. 8 exactly). The position term −kω D_m
  Δq also acts on static displacements: through the transmission pads (a static x displacement of a
  magnet raises its flux, which raises its friction force, which pushes it further) it is a positive
  feedback at zero frequency, which diverges (a real eigenvalue) above a small k;
* "model" (default) — the same demand for every motion, with the model's acceleration instead of the
  harmonic one: e = Δφ + (k/ω) D_m Δq̇ obeys ė = A_φφ e if
  B_φ K = A_φx + (k/ω) D_m A_q̈x − A_φφ [0, (k/ω) D_m, I] (full state: q, q̇ and φ). In every closed-loop
  mode Δφ = −(k/ω) α̇ exactly; no flux at rest, so no static divergence. Both forms agree for the
  harmonic mode at ω; constant-force (k = 0) is the same law in both.

With fewer inputs than magnets B_φ (4 × n_s) has rank n_s < 4 and K is the least-squares solution:
only the part of the demand in the range of B_φ is reached (:attr:`Design.reach`: the reached share of
the anti-phase demand on the open-loop mode, :attr:`Design.reach_cancel`: of the constant-force demand).
The closed loop is A_cl = A − B K.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from electromagnetics.circuit import SOURCE_NAMES
from mtb_mbs.model import core as mc
from mtb_mbs.mbs.feedback import GainSchedule
from mtb_mbs.mbs.full_system import FullSystem
from mtb_mbs.stability.control import ControlError, check_control, stable_gain_window
from mtb_mbs.stability.eigen import eigen_of_jacobian

KMH = 1.0 / 3.6
STRATEGIES = ("constant-force", "anti-phase")
FORMS = ("model", "harmonic")


def _require_voltage(fs: FullSystem):
    if fs.core.supply.regulation != "voltage":
        raise ControlError("active control acts on the source voltages; supply.regulation = 'current' leaves them to "
                           "the chopper's current loop (use supply.regulation = 'voltage')")
    sup = fs.core.supply
    if not sup.voltage_limit_V > sup.u_B_V:
        # the law clips u_B + Δu to ±U_max: a limit at or below u_B would lower the supply voltage at every
        # step, away from the steady state the gains are designed about
        raise ControlError(f"supply.voltage_limit_V = {sup.voltage_limit_V:g}: with active control it must be in "
                           f"(supply.u_B_V = {sup.u_B_V:g}, 1e4] V (headroom for the control offsets)")


def velocity_map(fs: FullSystem, x0) -> np.ndarray:
    """D_m (4, 12): α̇_k = D_m Δq̇, the contacts' normal-force-weighted mean longitudinal velocity
    of magnet k as a yaw rate about the corner-yaw mode's pivot, ṽ_k = −ℓ_k α̇_k (module docstring)."""
    core = fs.core
    q0 = np.asarray(x0[:12], float).reshape(4, 3)
    ev = mc.evaluate(dataclasses.replace(core, circuit="quarter"), q0, np.zeros((4, 3)), np.asarray(x0[24:28]),
                     1.0, 0.0)
    _, _, rho_x, rho_y = mc.contact_kinematics(core, q0, np.zeros((4, 3)))
    from geometry.modal import mode_pivots
    piv = mode_pivots(fs.modes, fs.corner_yaw_index)      # (4, 2) ξ_P, η_P
    eta = np.asarray(core.contacts.eta_m, float)
    D = np.zeros((4, 12))
    for k in range(4):
        c = ev.F_N[k] / ev.F_N[k].sum()
        ell = abs(piv[k, 1] - float(c @ eta))
        # u̇_x,e = ẋ_k − ρ_y,e ψ̇_k (exact kinematics at the steady state, q̇0 = 0)
        D[k, 3 * k] = -1.0 / ell
        D[k, 3 * k + 2] = float(c @ rho_y[k]) / ell
    return D


@dataclass
class Design:
    """The control law at one velocity (module docstring)."""

    v_v: float
    x0: np.ndarray          # quasi-steady state (n,)
    A: np.ndarray           # open-loop Jacobian (n, n)
    B: np.ndarray           # ∂f/∂Δu (n, n_s)
    K: np.ndarray           # (n_s, 28) on (Δq, Δq̇, Δφ)
    omega: float            # open-loop angular frequency of the corner-yaw mode [rad/s]
    D_m: np.ndarray         # (4, 12)
    strategy: str
    k: float
    form: str
    reach: float            # share of the anti-phase demand (the flux ∝ α̇) the sources reach on the open-loop mode
    reach_cancel: float = 1.0   # share of the constant-force demand (cancel the flux's response to the motion)

    @property
    def A_cl(self) -> np.ndarray:
        n = self.A.shape[0]
        Kfull = np.zeros((self.K.shape[0], n))
        Kfull[:, :28] = self.K
        return self.A - self.B @ Kfull


def _demand(A, D, w, k, form):
    """R (4, 28) with B_φ K = R (module docstring)."""
    R = np.zeros((4, 28))
    App = A[24:28, 24:28]
    if form == "harmonic":
        R[:, 0:12] = A[24:28, 0:12] - k * w * D
        R[:, 12:24] = A[24:28, 12:24] - (k / w) * (App @ D)
    else:
        R[:, :] = A[24:28, :28] + (k / w) * (D @ A[12:24, :28])
        R[:, 12:24] -= (k / w) * (App @ D)
        R[:, 24:28] -= App
    return R


def _share(Bp, R, xh):
    """|⟨R x̂, P R x̂⟩| / |R x̂|², P = B_φ B_φ⁺ the projection onto the reachable flux inputs."""
    dem = R @ xh[:28]
    got = Bp @ (np.linalg.pinv(Bp) @ dem)
    n = np.vdot(dem, dem).real
    return float(np.abs(np.vdot(dem, got)) / n) if n > 0 else 1.0


def _gains(A, B, D, w, k, form, mode_vec=None):
    R = _demand(A, D, w, k, form)
    Bp = B[24:28]
    K = np.linalg.pinv(Bp) @ R
    reach = None
    if mode_vec is not None:    # on the open-loop mode: the dissipative demand (per unit k) and the cancellation
        R0 = _demand(A, D, w, 0.0, form)
        reach = (_share(Bp, _demand(A, D, w, 1.0, form) - R0, mode_vec), _share(Bp, R0, mode_vec))
    return K, reach


def design(fs: FullSystem, v_v: float, strategy: str, k: float = 0.0, x0=None, form: str = "model") -> Design:
    """The gains of a strategy at v_v from the full model's linearization (module docstring)."""
    if strategy not in STRATEGIES:
        raise ControlError(f"control = {strategy!r}; allowed for the full model: {', '.join(STRATEGIES)}")
    if form not in FORMS:
        raise ControlError(f"control form = {form!r}; allowed: {', '.join(FORMS)}")
    k = check_control(strategy, k if strategy == "anti-phase" else None)
    _require_voltage(fs)
    v_v = float(v_v)
    if x0 is None:
        x0 = fs.steady_cached(v_v)
    x0 = np.asarray(x0, float)
    A = fs.jacobian(x0, v_v)
    B = fs.model.input_matrix()
    e = fs.mode_eigen(eigen_of_jacobian(A, v_v, x0))
    w = float(e.eigvals[e.crit].imag) if e is not None else 2 * np.pi * float(fs.modes.freq_hz[fs.corner_yaw_index])
    D = velocity_map(fs, x0)
    K, reach = _gains(A, B, D, w, k, form, None if e is None else e.eigvecs[:, e.crit])
    reach = (float("nan"), float("nan")) if reach is None else reach
    return Design(v_v=v_v, x0=x0, A=A, B=B, K=K, omega=w, D_m=D, strategy=strategy, k=float(k), form=form,
                  reach=reach[0], reach_cancel=reach[1])


def designs(fs: FullSystem, v_values, strategy: str, k: float = 0.0, form: str = "model") -> list[Design]:
    """Designs along the velocities (each quasi-steady state from the previous one)."""
    out, x = [], None
    for v in v_values:
        x = fs.steady_state(float(v), x) if x is not None else fs.steady_cached(float(v))
        out.append(design(fs, v, strategy, k, x0=x, form=form))
    return out


def with_gain(d: Design, k: float) -> Design:
    """The same linearization with another anti-phase gain (cheap: no new steady state)."""
    k = check_control("anti-phase", k)
    K, _ = _gains(d.A, d.B, d.D_m, d.omega, k, d.form)
    return dataclasses.replace(d, K=K, k=float(k), strategy="anti-phase")


def schedule(fs: FullSystem, v_values, strategy: str, k: float = 0.0, ds: list | None = None,
             form: str = "model") -> GainSchedule:
    """The gain table of a strategy over the velocities (for the time simulation, ``mbs.feedback``)."""
    ds = designs(fs, v_values, strategy, k, form=form) if ds is None else ds
    order = np.argsort([d.v_v for d in ds])
    ds = [ds[i] for i in order]
    return GainSchedule(v_m_s=np.array([d.v_v for d in ds]), K=np.array([d.K for d in ds]),
                        x0=np.array([d.x0[:28] for d in ds]), u_limit_V=float(fs.core.supply.voltage_limit_V),
                        strategy=strategy, k_Wb_per_rad=float(k),
                        source_names=SOURCE_NAMES[fs.core.supply.wiring], form=ds[0].form)


def closed_loop_eigen(fs: FullSystem, d: Design):
    """(EigenResult of A_cl, the corner-yaw mode's EigenResult or None)."""
    e = eigen_of_jacobian(d.A_cl, d.v_v, d.x0)
    return e, fs.mode_eigen(e)


def _worst(ds, k):
    return max(float(np.linalg.eigvals(with_gain(d, k).A_cl).real.max()) for d in ds)


def gain_window(fs: FullSystem, v_values=None, *, ds=None, form: str = "model", k_lo: float = 1e-4,
                k_hi: float = 1e2, n_grid: int = 121, rel_tol: float = 1e-3, margin: float = 0.0):
    """Stable range [k_min, k_max] (Wb/rad) of the anti-phase gain over the velocities (default
    150 → 0.5 km/h, 40 points): every eigenvalue of A_cl(k) in the left half-plane at every velocity
    (``stability.control.stable_gain_window``). Raises ControlError if no gain of the grid is stable."""
    from mtb_mbs.stability.hopf import velocity_grid_kmh
    if ds is None:
        v_values = velocity_grid_kmh(150, 0.5, 40) * KMH if v_values is None else v_values
        ds = designs(fs, v_values, "anti-phase", 0.0, form=form)
    return stable_gain_window(lambda k: _worst(ds, k), k_lo=k_lo, k_hi=k_hi, n_grid=n_grid, rel_tol=rel_tol,
                              margin=margin)


def mode_flux(fs: FullSystem, J, v_v: float, x0):
    """Per magnet, in the corner-yaw mode of the Jacobian J (open or closed loop), made harmonic as in
    thesis Eq. 5 (velocities iω·positions, ω = Im λ; ``stability.energy.harmonic_mode``):
    (φ̂_k/α̂_k [Wb/rad], phase of Δφ_k relative to α̇_k [deg] in (−180, 180], D_m) with α the yaw about
    the mode's pivot (module docstring). Anti-phase demands ±180°; the flux in phase with α (±90°)
    does no work; the phase's distance from 0 is the lag η of thesis Eq. 5 (energy input ∝ cos η).
    None if J has no corner-yaw mode."""
    e = fs.mode_eigen(eigen_of_jacobian(J, v_v, x0))
    if e is None:
        return None
    w = float(e.eigvals[e.crit].imag)
    xh = e.eigvecs[:, e.crit]
    D = velocity_map(fs, x0)
    a = D @ xh[:12]                    # α_k (complex amplitude)
    phi = xh[24:28]
    return np.abs(phi / a), np.degrees(np.angle(phi / (1j * w * a))), D


def flux_phase(d: Design, fs: FullSystem):
    """:func:`mode_flux` of the closed loop of a design: (φ̂_k/α̂_k, phase of Δφ_k to α̇_k in deg)."""
    r = mode_flux(fs, d.A_cl, d.v_v, d.x0)
    if r is None:
        raise ControlError(f"no corner-yaw mode in the closed loop at {d.v_v / KMH:.2f} km/h")
    return r[0], r[1]


def scenario_control(model, sc):
    """The gain schedule of a scenario's [control] table for an assembled model (``mbs.assembly.MbsModel``)
    and a dict describing it (strategy, form, inputs, gain and gain window, closed-loop stability at the
    design velocities): designs at ``n_velocities`` velocities from the manoeuvre's highest velocity down
    to ``v_min_kmh`` (``stability.hopf.velocity_grid_kmh``); the anti-phase gain defaults to 1.05 k_min."""
    from mtb_mbs.mbs.full_rhs import FullModel
    from mtb_mbs.stability.hopf import velocity_grid_kmh

    ctl = sc.control
    man = sc.manoeuvre
    fs = FullSystem.from_model(FullModel.from_model(model), u_B=model.drive.u_on_V)
    v_hi = max(man.initial_velocity_kmh, man.final_velocity_kmh)
    v = velocity_grid_kmh(v_hi, ctl.v_min_kmh, ctl.n_velocities) * KMH
    ds = designs(fs, v, ctl.strategy, 0.0, form=ctl.form)
    info = {"strategy": ctl.strategy, "form": ctl.form, "inputs": list(SOURCE_NAMES[fs.core.supply.wiring]),
            "voltage_limit_V": float(fs.core.supply.voltage_limit_V),
            "design_velocities_kmh": [float(x) / KMH for x in v],
            "reach": [d.reach if ctl.strategy == "anti-phase" else d.reach_cancel for d in ds]}
    k = 0.0
    if ctl.strategy == "anti-phase":
        try:
            k_min, k_max = gain_window(fs, ds=ds)
        except ControlError as exc:
            if ctl.gain_Wb_per_rad is None:
                raise ControlError(f"{sc.path}: control.gain_Wb_per_rad not given and {exc}") from None
            k_min = k_max = None
            info["gain_window_error"] = str(exc)
        k = 1.05 * k_min if ctl.gain_Wb_per_rad is None else float(ctl.gain_Wb_per_rad)
        ds = [with_gain(d, k) for d in ds]
        info.update(k_min_Wb_per_rad=k_min, k_max_Wb_per_rad=k_max)
    info["gain_Wb_per_rad"] = k
    cy, mx = [], []
    for d in ds:
        e, ec = closed_loop_eigen(fs, d)
        mx.append(float(e.eigvals.real.max()))
        cy.append(None if ec is None else float(ec.eigvals[ec.crit].real))
    info["closed_loop_max_real_per_s"] = mx
    info["closed_loop_corner_yaw_real_per_s"] = cy
    info["closed_loop_stable"] = bool(max(mx) < 0)
    j = int(np.argmax(mx))
    rng = f"{v_hi:.3g} -> {ctl.v_min_kmh:.3g} km/h"
    info["closed_loop_verdict"] = (
        f"closed loop stable at every design velocity {rng} (max Re λ = {max(mx):.3g} 1/s)" if max(mx) < 0 else
        f"closed loop NOT stable: max Re λ = {mx[j]:.3g} 1/s at {v[j] / KMH:.3g} km/h (design velocities {rng})")
    return schedule(fs, v, ctl.strategy, k, ds=ds, form=ctl.form), info
