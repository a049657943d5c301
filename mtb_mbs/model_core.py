"""Per-element physics shared by the Exudyn model and the reduced models.

One place for: contact-point kinematics (exact rigid body or the linear
small-displacement form of MODEL §1), air gaps (§3), element fluxes of the
magnetic equivalent circuit (§3), magnetic forces by virtual work (§3),
regularized friction (§4), generalized forces on the corners, the coupled
circuit rates (§3) and the mechanical power of the contact forces (thesis Eq. 4).

Shapes: m magnets (4 for the full circuit, 1 for the quarter circuit), n_c
contact points per magnet (the brake elements, or condensed branches).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from electromagnetics.airgap import air_gap, air_gap_dyy
from electromagnetics.circuit import full_circuit_rates, quarter_circuit_rate
from electromagnetics.forces import attraction, lateral_force
from electromagnetics.mec import (
    effective_reluctance,
    element_fluxes,
    element_reluctances,
    iron_reluctances,
    motional_reluctance,
    motional_weights,
)
from electromagnetics.params import AirGap, MagnetCircuit, SupplyCircuit
from electromagnetics.steady import steady_state_full, steady_state_quarter
from geometry.layout import element_layout_arrays

from .friction import friction_force, friction_force_x
from .params import BrakeParams

KINEMATICS = ("exact", "linear")
CIRCUITS = ("full", "quarter")


@dataclass(frozen=True)
class ContactSet:
    """Contact points (brake elements or condensed branches) of one magnet.

    xi_m, eta_m: body coordinates of the contact points; area_m2: effective pole
    areas A_e; R_fe_per_H: iron reluctance of each branch; w_motional: weights of
    the motional eddy MMF; preload_N: non-magnetic normal force share.
    """

    xi_m: np.ndarray
    eta_m: np.ndarray
    area_m2: np.ndarray
    R_fe_per_H: np.ndarray
    w_motional: np.ndarray
    preload_N: np.ndarray

    def __post_init__(self):
        n = np.asarray(self.xi_m).shape
        for name in ("eta_m", "area_m2", "R_fe_per_H", "w_motional", "preload_N"):
            if np.asarray(getattr(self, name)).shape != n:
                raise ValueError(f"ContactSet.{name}: shape {np.asarray(getattr(self, name)).shape} != {n}")
        if np.any(np.asarray(self.area_m2) <= 0):
            raise ValueError("ContactSet.area_m2: must be > 0")

    @property
    def n(self) -> int:
        return int(np.asarray(self.xi_m).size)

    def condensed(self, groups: Sequence[Sequence[int]]) -> "ContactSet":
        """Condense groups of parallel branches into one branch each.

        The branches of a group are assumed aligned (same gap): areas add, the
        iron reluctances combine in parallel, the contact point is the area
        centroid, the motional weight is area-weighted (exact for R_e ∝ 1/A_e),
        the preloads add. Used by the corner and the one-contact models (MODEL §6).
        """
        xi, eta, A, Rfe, w, pre = [], [], [], [], [], []
        for g in groups:
            g = np.asarray(g, dtype=int)
            a = self.area_m2[g]
            A.append(a.sum())
            xi.append(np.sum(a * self.xi_m[g]) / a.sum())
            eta.append(np.sum(a * self.eta_m[g]) / a.sum())
            Rfe.append(1.0 / np.sum(1.0 / self.R_fe_per_H[g]))
            w.append(np.sum(a * self.w_motional[g]) / a.sum())
            pre.append(self.preload_N[g].sum())
        f = lambda v: np.asarray(v, dtype=float)  # noqa: E731
        return ContactSet(f(xi), f(eta), f(A), f(Rfe), f(w), f(pre))


def contacts_from_params(p: BrakeParams) -> ContactSet:
    """The distributed contacts of the brake elements (n_e per magnet)."""
    arr = element_layout_arrays(p.frame, p.elements)
    area = np.asarray(arr.area_m2, dtype=float)
    return ContactSet(
        xi_m=np.asarray(arr.xi_m, dtype=float),
        eta_m=np.asarray(arr.eta_m, dtype=float),
        area_m2=area,
        R_fe_per_H=iron_reluctances(area, p.magnet),
        w_motional=motional_weights(area.size, p.magnet.lead_decay),
        preload_N=p.preload_N * area / area.sum(),
    )


@dataclass(frozen=True)
class CoreModel:
    """Everything the per-element physics needs, resolved once at assembly."""

    contacts: ContactSet
    air_gap: AirGap
    magnet: MagnetCircuit
    supply: SupplyCircuit
    law: Any
    eps_v_m_per_s: float
    lateral_friction: bool = True
    kinematics: str = "exact"
    circuit: str = "full"
    friction_on: bool = True

    def __post_init__(self):
        if self.kinematics not in KINEMATICS:
            raise ValueError(f"kinematics = {self.kinematics!r}: allowed {KINEMATICS}")
        if self.circuit not in CIRCUITS:
            raise ValueError(f"circuit = {self.circuit!r}: allowed {CIRCUITS}")

    @property
    def n_magnets(self) -> int:
        return 4 if self.circuit == "full" else 1


def core_from_params(p: BrakeParams, *, kinematics: str = "exact", circuit: str = "full",
                     lateral_friction: bool | None = None, contacts: ContactSet | None = None,
                     friction_on: bool = True) -> CoreModel:
    """Resolve a parameter set into a CoreModel (friction law, contacts)."""
    return CoreModel(
        contacts=contacts_from_params(p) if contacts is None else contacts,
        air_gap=p.air_gap,
        magnet=p.magnet,
        supply=p.supply,
        law=p.friction.law,
        eps_v_m_per_s=p.friction.eps_v_m_per_s,
        lateral_friction=p.friction.lateral if lateral_friction is None else bool(lateral_friction),
        kinematics=kinematics,
        circuit=circuit,
        friction_on=friction_on,
    )


@dataclass
class CoreEval:
    """Result of evaluate(); arrays (m, n_c) unless noted."""

    dy: np.ndarray
    gap: np.ndarray
    R: np.ndarray
    R_eff: np.ndarray  # (m,)
    phi_e: np.ndarray
    F_z: np.ndarray
    F_y: np.ndarray
    F_N: np.ndarray
    u_dot: np.ndarray  # (m, n_c, 2)
    v_r: np.ndarray  # (m, n_c, 2)
    F_R: np.ndarray  # (m, n_c, 2)
    F_point: np.ndarray  # (m, n_c, 2)
    Q: np.ndarray  # (m, 3)
    phidot: np.ndarray  # (m,)
    i: np.ndarray  # (2,) or (1,)
    P_contact: np.ndarray
    extra: dict = field(default_factory=dict)


def contact_kinematics(core: CoreModel, q, qd):
    """Lateral offsets dy (m,n_c), contact velocities u̇ (m,n_c,2) and moment arms
    (rho_x, rho_y) (m,n_c) of the contact points.

    exact: r_C = r_k + A(ψ)(ξ, η); linear (MODEL §1): u_x = x − ηψ, u_y = y + ξψ,
    moment arms (ξ, η) so that Q_ψ = ξF_y − ηF_x is the virtual work of the
    linearized kinematics.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    cs = core.contacts
    x, y, psi = q[:, 0:1], q[:, 1:2], q[:, 2:3]
    xd, yd, psid = qd[:, 0:1], qd[:, 1:2], qd[:, 2:3]
    xi, eta = cs.xi_m, cs.eta_m
    if core.kinematics == "exact":
        c, s = np.cos(psi), np.sin(psi)
        rho_x = xi * c - eta * s
        rho_y = xi * s + eta * c
        dy = y + rho_y
        u_dot = np.stack([xd - psid * rho_y, yd + psid * rho_x], axis=-1)
    else:
        rho_x = np.broadcast_to(xi, (q.shape[0], xi.size))
        rho_y = np.broadcast_to(eta, (q.shape[0], xi.size))
        dy = y + eta + xi * psi
        u_dot = np.stack([xd - eta * psid, yd + xi * psid], axis=-1)
    return dy, u_dot, rho_x, rho_y


def magnet_reluctances(core: CoreModel, dy, v_v):
    """Gaps, branch reluctances, R_eff and R_v of every magnet for offsets dy."""
    cs = core.contacts
    gap = air_gap(dy, 0.0, core.air_gap)
    R = element_reluctances(gap, cs.area_m2, cs.R_fe_per_H)
    Rv = motional_reluctance(v_v, core.magnet)
    R_eff = effective_reluctance(R, cs.w_motional, Rv)
    return gap, R, R_eff, Rv


def evaluate(core: CoreModel, q, qd, phi, v_v: float, u_B: float) -> CoreEval:
    """All contact, magnetic and circuit quantities at one state (MODEL §3-4)."""
    cs = core.contacts
    dy, u_dot, rho_x, rho_y = contact_kinematics(core, q, qd)
    gap, R, R_eff, Rv = magnet_reluctances(core, dy, v_v)
    phi = np.asarray(phi, dtype=float)
    phi_e = element_fluxes(phi, R, cs.w_motional, Rv, R_eff)
    F_z = attraction(phi_e, cs.area_m2)
    F_y = lateral_force(F_z, dy, core.air_gap)
    F_N = F_z + cs.preload_N
    v_r = u_dot.copy()
    v_r[..., 0] += v_v
    if not core.friction_on:
        F_R = np.zeros_like(v_r)
    elif core.lateral_friction:
        F_R = friction_force(v_r, F_N, core.law, core.eps_v_m_per_s)
    else:
        F_R = np.zeros_like(v_r)
        F_R[..., 0] = friction_force_x(v_r[..., 0], F_N, core.law, core.eps_v_m_per_s)
    F_point = F_R.copy()
    F_point[..., 1] += F_y
    Q = np.stack(
        [
            F_point[..., 0].sum(axis=-1),
            F_point[..., 1].sum(axis=-1),
            np.sum(rho_x * F_point[..., 1] - rho_y * F_point[..., 0], axis=-1),
        ],
        axis=-1,
    )
    if core.circuit == "full":
        phidot, i = full_circuit_rates(phi, R_eff, u_B, core.magnet, core.supply)
    else:
        phidot, i = quarter_circuit_rate(phi, R_eff, u_B, core.magnet, core.supply)
        phidot = np.atleast_1d(phidot)
        i = np.atleast_1d(i)
    P_contact = np.sum(F_point * u_dot, axis=-1)
    return CoreEval(dy, gap, R, R_eff, phi_e, F_z, F_y, F_N, u_dot, v_r, F_R, F_point, Q, phidot, i, P_contact)


def steady_flux(core: CoreModel, q, v_v: float, u_B: float):
    """Fluxes with φ̇ = 0 at frozen geometry q (m,3): Ohm's law currents, φ = N i/R_eff."""
    q = np.asarray(q, dtype=float)
    dy, _, _, _ = contact_kinematics(core, q, np.zeros_like(q))
    _, _, R_eff, _ = magnet_reluctances(core, dy, v_v)
    if core.circuit == "full":
        phi, _ = steady_state_full(R_eff, u_B, core.magnet, core.supply)
    else:
        phi, _ = steady_state_quarter(R_eff, u_B, core.magnet, core.supply)
    return np.atleast_1d(phi)


def magnetic_lateral_stiffness(core: CoreModel, phi, v_v: float = 0.0):
    """Lateral stiffness of the magnetic self-centring forces, (3m, 3m).

    k_e = F_z,e ∂²s/∂Δy² at the centred position (∂s/∂Δy = 0 there, so flux
    changes do not enter to first order); per corner Σ k_e [0,1,ξ_e]ᵀ[0,1,ξ_e].
    """
    m = core.n_magnets
    q0 = np.zeros((m, 3))
    ev = evaluate(core, q0, q0, phi, v_v, 0.0)
    k = ev.F_z * air_gap_dyy(ev.dy, core.air_gap)
    K = np.zeros((3 * m, 3 * m))
    xi = core.contacts.xi_m
    for j in range(m):
        g = np.stack([np.zeros_like(xi), np.ones_like(xi), xi])  # (3, n_c)
        K[3 * j:3 * j + 3, 3 * j:3 * j + 3] = (g * k[j]) @ g.T
    return K
