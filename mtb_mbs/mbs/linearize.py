"""Linearization of the assembled Exudyn model incl. the flux states (MODEL §5, §7).

Exudyn's own linearization (ComputeODE2Eigenvalues) ignores ODE1 states, so
the first-order right-hand side ẋ = f(x), x = (q, q̇, φ) ∈ R²⁸, is evaluated
from the ASSEMBLED system: set the state in ``mbs.systemData``, let the
explicit solver interface compute the ODE2 residual (K, D, pads, user forces)
and the ODE1 residual (flux rates), and solve with the system mass matrix:
q̈ = M⁻¹ r₂. The Jacobian A = ∂f/∂x follows by central differences.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import exudyn as exu
import scipy.optimize as so

from mtb_mbs.mbs.assembly import Drive, MbsModel

_CUR = exu.ConfigurationType.Current
N_STATE = 28


class AssembledRHS:
    """f(t, x) of the assembled model (condensed frame: x = (q, q̇, φ))."""

    def __init__(self, model: MbsModel):
        if not model._contiguous:
            raise NotImplementedError("linearization: condensed frame only (frame='condensed')")
        self.model = model
        mbs = model.mbs
        ss = exu.SimulationSettings()
        ss.solution.file.write = False
        ss.timeIntegration.verboseMode = 0
        ss.timeIntegration.solverType = exu.DynamicSolverType.DOPRI5
        self.solver = exu.MainSolverExplicit()
        if not self.solver.InitializeSolver(mbs, ss):
            raise RuntimeError("Exudyn could not initialize the solver for the linearization")
        self.solver.ComputeMassMatrix(mbs)
        self.Minv = np.linalg.inv(np.asarray(self.solver.GetSystemMassMatrix()))
        self.n2 = model.n_ode2

    def __call__(self, t: float, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        mbs, sd = self.model.mbs, self.model.mbs.systemData
        sd.SetTime(float(t), configurationType=_CUR)
        sd.SetODE2Coordinates(list(x[:12]), configuration=_CUR)
        sd.SetODE2Coordinates_t(list(x[12:24]), configuration=_CUR)
        sd.SetODE1Coordinates(list(x[24:28]), configuration=_CUR)
        self.solver.ComputeODE2RHS(mbs)
        r2 = np.array(self.solver.GetSystemResidual())[: self.n2]
        self.solver.ComputeODE1RHS(mbs)
        r1 = np.array(self.solver.GetSystemResidual())[self.n2:]
        return np.concatenate([x[12:24], self.Minv @ r2, r1])


@contextlib.contextmanager
def constant_inputs(model: MbsModel, v_v: float, u_B: float):
    """Temporarily hold v_v and u_B constant (quasi-steady analysis)."""
    old = model.drive
    model.drive = Drive(v0_m_s=float(v_v), u_on_V=float(u_B))
    try:
        yield model
    finally:
        model.drive = old


def quasi_steady_state(model: MbsModel, v_v: float, u_B: float | None = None, x_guess=None,
                       tol: float = 1e-12) -> np.ndarray:
    """x₀ with q̇ = 0, q̈ = 0, φ̇ = 0 at constant v_v (MODEL §7), from the assembled RHS."""
    from mtb_mbs.model import core as mc

    u = model.drive.u_on_V if u_B is None else float(u_B)
    with constant_inputs(model, v_v, u):
        f = AssembledRHS(model)
        if x_guess is None:
            phi0 = mc.steady_flux(model.core, np.zeros((4, 3)), v_v, u)
            x_guess = np.concatenate([np.zeros(24), phi0])
        x_guess = np.asarray(x_guess, dtype=float)
        # scale: accelerations are q̈ = M⁻¹r₂; solve r₂ = 0 (forces, N) and φ̇ = 0 (Wb/s)
        phis = max(float(np.abs(x_guess[24:]).max()), 1e-6)
        qs = 1e-4

        def res(z):
            x = np.concatenate([z[:12] * qs, np.zeros(12), z[12:] * phis])
            xd = f(0.0, x)
            return np.concatenate([(model.M @ xd[12:24]) * qs / 1e3, xd[24:] / phis])

        z0 = np.concatenate([x_guess[:12] / qs, x_guess[24:] / phis])
        sol = so.root(res, z0, method="hybr", tol=tol)
        z = sol.x
        r = np.abs(res(z)).max()
        if not np.all(np.isfinite(z)) or r > 1e-6:
            raise RuntimeError(f"quasi-steady state at v_v = {v_v:g} m/s not found (residual {r:.3g})")
        return np.concatenate([z[:12] * qs, np.zeros(12), z[12:] * phis])


def jacobian(model: MbsModel, x0, v_v: float, u_B: float | None = None, rel_step: float = 1e-6,
             freeze_flux: bool = False) -> np.ndarray:
    """A = ∂f/∂x (28×28) at x0 by central differences of the assembled RHS.

    freeze_flux=True zeroes the flux rows (φ held constant: mechanics only).
    """
    u = model.drive.u_on_V if u_B is None else float(u_B)
    x0 = np.asarray(x0, dtype=float)
    scale = np.concatenate([np.full(12, 1e-4), np.full(12, 1e-3), np.full(4, max(np.abs(x0[24:]).max(), 1e-3))])
    A = np.empty((N_STATE, N_STATE))
    with constant_inputs(model, v_v, u):
        f = AssembledRHS(model)
        for j in range(N_STATE):
            h = rel_step * max(abs(x0[j]), scale[j])
            xp = x0.copy()
            xm = x0.copy()
            xp[j] += h
            xm[j] -= h
            A[:, j] = (f(0.0, xp) - f(0.0, xm)) / (2 * h)
    if freeze_flux:
        A[24:, :] = 0.0
    return A


@dataclass
class Linearization:
    v_v_m_s: float
    x0: np.ndarray
    A: np.ndarray
    eigenvalues: np.ndarray          # sorted by decreasing real part
    critical: complex                # oscillatory eigenvalue with the largest real part
    critical_frequency_hz: float

    @property
    def stable(self) -> bool:
        return bool(np.max(self.eigenvalues.real) < 0.0)


def critical_eigenvalue(ev) -> complex:
    """The eigenvalue with Im > 0 and the largest real part (the mode that goes unstable)."""
    ev = np.asarray(ev)
    osc = ev[ev.imag > 1e-6]
    if osc.size == 0:
        return complex(ev[np.argmax(ev.real)])
    return complex(osc[np.argmax(osc.real)])


def linearize(model: MbsModel, v_v: float, u_B: float | None = None, x_guess=None) -> Linearization:
    """Quasi-steady state, Jacobian, eigenvalues and the critical frequency at v_v."""
    x0 = quasi_steady_state(model, v_v, u_B, x_guess)
    A = jacobian(model, x0, v_v, u_B)
    ev = np.linalg.eigvals(A)
    ev = ev[np.argsort(-ev.real)]
    lam = critical_eigenvalue(ev)
    return Linearization(float(v_v), x0, A, ev, lam, abs(lam.imag) / (2 * np.pi))


def frame_frequencies(model: MbsModel, x0, v_v: float = 0.0) -> np.ndarray:
    """Undamped frame eigenfrequencies (Hz) of the assembled model with the flux frozen.

    Stiffness K = −M ∂q̈/∂q from the assembled RHS (frame, pads and the
    magnetic lateral stiffness of the user forces); generalized eigenproblem
    K v = ω² M v.
    """
    import scipy.linalg as sl

    A = jacobian(model, x0, v_v, freeze_flux=True)
    K = -model.M @ A[12:24, :12]
    K = 0.5 * (K + K.T)
    w2 = sl.eigh(K, model.M, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)


def velocity_sweep(model: MbsModel, v_m_s, u_B: float | None = None) -> list[Linearization]:
    """Linearizations along a list of velocities (each quasi-steady state starts from the previous one)."""
    out, x = [], None
    for v in v_m_s:
        try:
            lin = linearize(model, float(v), u_B, x_guess=x)
        except RuntimeError:
            lin = linearize(model, float(v), u_B)
        x = lin.x0
        out.append(lin)
    return out
