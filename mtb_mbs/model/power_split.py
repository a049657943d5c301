"""The mechanical power of the contact and magnetic forces split by mechanism (thesis Eq. 4-5):
one implementation for the reduced models (``mtb_mbs.reduced``) and the full model
(``mtb_mbs.mbs.full_system``), evaluated on ``model.core.evaluate`` results."""
from __future__ import annotations

import dataclasses

import numpy as np

from mtb_mbs.model import core as mc


def slip_speed(core: mc.CoreModel, ev: mc.CoreEval):
    """Sliding speed the friction law sees: |v_r| (in-plane friction) or
    |v_r,x| (x-only friction of the minimal model), (rows, n_c)."""
    if core.lateral_friction:
        return np.linalg.norm(ev.v_r, axis=-1)
    return np.abs(ev.v_r[..., 0])


def tile_rows(ev: mc.CoreEval, N: int) -> mc.CoreEval:
    """Repeat the 4 rows of a single-state evaluation for N states (arrays with a leading axis of 4)."""
    def t(a):
        a = np.asarray(a)
        if a.ndim >= 1 and a.shape[0] == 4:
            return np.tile(a, (N,) + (1,) * (a.ndim - 1))
        return a
    return dataclasses.replace(ev, **{f.name: t(getattr(ev, f.name)) for f in dataclasses.fields(ev)
                                      if f.name != "extra"})


def power_split(core: mc.CoreModel, ev: mc.CoreEval, ev0: mc.CoreEval, ev_vehicle: mc.CoreEval | None = None):
    """Mechanical power of the contact and magnetic forces (thesis Eq. 4)
    split by mechanism (thesis Eq. 5), per state row (sums over magnets and
    contacts; leading axis = rows; ev0: the quasi-steady state's evaluation with the same rows).

    F_R(v_r, F_N) = F_R(v_r, F_N0) + [F_R(v_r, F_N) − F_R(v_r, F_N0)]:
    * "falling_friction": [F_R,x(v_r, F_N0) − F_R0,x] u̇_x (velocity dependence
      of friction at the quasi-steady normal force),
    * "lateral_friction": F_R,y(v_r, F_N0) u̇_y (only with lateral friction),
    * "em_coupling": [F_R(v_r, F_N) − F_R(v_r, F_N0)]·u̇ (the fluctuating
      magnetic normal force times friction, K_EM,1),
    * "self_centring": (F_y − F_y0) u̇_y (lateral magnetic force, K_EM,2;
      its pure stiffness part does no net work over a period).
    With ``ev_vehicle`` (the same states evaluated with the motional eddy MMF at the vehicle speed
    instead of each element's sliding speed) the normal-force term is split further:
    "em_coupling" = [F_R(v_r, F_N,veh) − F_R(v_r, F_N0)]·u̇ and "motional_eddy" =
    [F_R(v_r, F_N) − F_R(v_r, F_N,veh)]·u̇ (the part of the normal-force fluctuation due to the
    sliding-speed dependence of the motional eddy currents).
    Constant parts (F_R0, F_y0) are subtracted: their work over a closed
    period is zero (∮u̇ dt = 0), so the period integrals are exact.
    """
    u = ev.u_dot
    F_N0 = np.broadcast_to(ev0.F_N, ev.F_N.shape)
    F_v = mc.contact_friction(core, ev.v_r, F_N0)
    F_R0 = ev0.F_R
    out = {
        "falling_friction": np.sum((F_v[..., 0] - F_R0[..., 0]) * u[..., 0], axis=-1),
        "self_centring": np.sum((ev.F_y - ev0.F_y) * u[..., 1], axis=-1),
    }
    if ev_vehicle is None:
        out["em_coupling"] = np.sum(np.sum((ev.F_R - F_v) * u, axis=-1), axis=-1)
    else:
        F_veh = mc.contact_friction(core, ev.v_r, ev_vehicle.F_N)
        out["em_coupling"] = np.sum(np.sum((F_veh - F_v) * u, axis=-1), axis=-1)
        out["motional_eddy"] = np.sum(np.sum((ev.F_R - F_veh) * u, axis=-1), axis=-1)
    if core.lateral_friction:
        out["lateral_friction"] = np.sum((F_v[..., 1] - F_R0[..., 1]) * u[..., 1], axis=-1)
    return out
