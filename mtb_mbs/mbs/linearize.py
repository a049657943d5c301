"""Linearization of the full model incl. the flux states (MODEL §5, §7).

Exudyn's own linearization (ComputeODE2Eigenvalues) ignores ODE1 states. The
first-order system ẋ = f(x), x = (q, q̇, φ) ∈ R²⁸, is linearized with the exact
Jacobian of the plain right-hand side ``mtb_mbs.mbs.full_rhs.FullModel`` built from the
assembled model's own core and matrices (analytic derivatives of the model core,
``model.core.rates_and_jacobian``); the quasi-steady state is found by Newton's
method with it. ``AssembledRHS`` evaluates f from the ASSEMBLED Exudyn system (set
the state in ``mbs.systemData``, let the explicit solver interface compute the ODE2
residual and the ODE1 residual, q̈ = M⁻¹ r₂); tests check FullModel against it to
round-off, and ``jacobian(..., method="fd")`` keeps its central differences.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import exudyn as exu

from mtb_mbs.mbs.assembly import Drive, MbsModel
from mtb_mbs.mbs.full_rhs import FullModel

_CUR = exu.ConfigurationType.Current
N_STATE = 28
JACOBIAN_METHODS = ("exact", "fd")


def full_model(model: MbsModel) -> FullModel:
    """The plain right-hand side of an assembled condensed-frame model (same core, matrices)."""
    if not model._contiguous:
        raise NotImplementedError("linearization: condensed frame only (frame='condensed')")
    return FullModel.from_model(model)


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
        sd.SetODE1Coordinates(list(x[24:]), configuration=_CUR)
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
    """x₀ with q̇ = 0, q̈ = 0, φ̇ = 0 at constant v_v (MODEL §7): Newton's method with the
    exact Jacobian (``FullModel.steady_state``); raises RuntimeError if none is found."""
    u = model.drive.u_on_V if u_B is None else float(u_B)
    return full_model(model).steady_state(float(v_v), u, x_guess, tol=min(float(tol), 1e-12))


def jacobian(model: MbsModel, x0, v_v: float, u_B: float | None = None, rel_step: float = 1e-6,
             freeze_flux: bool = False, method: str = "exact") -> np.ndarray:
    """A = ∂f/∂x (28×28) at x0 and constant inputs.

    method "exact": analytic (``FullModel.state_jacobian``); "fd": central differences of
    the assembled Exudyn RHS with steps rel_step·max(|x_j|, scale_j) (a cross-check; its
    flux rows are round-off dominated at about 1e-7). freeze_flux=True zeroes the flux
    rows (φ held constant: mechanics only).
    """
    if method not in JACOBIAN_METHODS:
        raise ValueError(f"method = {method!r}: allowed {JACOBIAN_METHODS}")
    u = model.drive.u_on_V if u_B is None else float(u_B)
    x0 = np.asarray(x0, dtype=float)
    n = full_model(model).n_state
    if method == "exact":
        A = full_model(model).state_jacobian(x0, float(v_v), u)
    else:
        scale = np.concatenate([np.full(12, 1e-4), np.full(12, 1e-3), np.full(4, max(np.abs(x0[24:28]).max(), 1e-3)),
                                np.maximum(np.abs(x0[28:]), 1e-3)])
        A = np.empty((n, n))
        with constant_inputs(model, v_v, u):
            f = AssembledRHS(model)
            for j in range(n):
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
