"""Generic stability toolkit (MODEL §7, thesis §3.3-3.5).

Works on any parametric autonomous system  x' = f(t, x, v_v)  given as an
object with a method ``rhs(t, x, v_v)`` (and optionally ``steady_state``,
``power_terms``, ``observables``, ``input_rhs`` used by the energy, time
simulation and control modules).  Plain callables are wrapped with
:class:`ParametricSystem`.

Velocities are in m/s inside; ``_kmh`` only at the user interface.
"""
from mtb_mbs.stability.steady import (ParametricSystem, SteadyStateError,
                                      quasi_steady_state, steady_branch)
from mtb_mbs.stability.jacobian import jacobian_fd, system_jacobian
from mtb_mbs.stability.eigen import eigen_analysis, EigenResult, critical_pair
from mtb_mbs.stability.hopf import (HopfPoint, SweepResult, velocity_sweep,
                                    find_hopf_points, velocity_grid_kmh, mode_of, hopf_modes)
from mtb_mbs.stability.energy import (EnergySplit, energy_linear_mode,
                                      energy_per_cycle, energy_sweep)
from mtb_mbs.stability.timesim import SimResult, simulate, limit_cycle_stats
from mtb_mbs.stability.periodic import (PeriodicOrbit, ShootingError, find_periodic_orbit,
                                        poincare_map, poincare_points)
from mtb_mbs.stability.branch import Branch, SpecialPoint
from mtb_mbs.stability.continuation import (ContinuationError, ContinuationOptions,
                                            ContinuationProblem, continue_cycles,
                                            continue_equilibria)
from mtb_mbs.stability.poincare import PoincareError, PoincareResult, classify, poincare_section
from mtb_mbs.stability.two_parameter import (HopfCurve, HopfCurveError, HopfFold,
                                             continue_hopf_curve)

__all__ = [
    "ParametricSystem", "SteadyStateError", "quasi_steady_state", "steady_branch",
    "jacobian_fd", "system_jacobian", "eigen_analysis", "EigenResult", "critical_pair",
    "HopfPoint", "SweepResult", "velocity_sweep", "find_hopf_points", "mode_of", "hopf_modes",
    "velocity_grid_kmh",
    "EnergySplit", "energy_linear_mode", "energy_per_cycle", "energy_sweep",
    "SimResult", "simulate", "limit_cycle_stats",
    "PeriodicOrbit", "ShootingError", "find_periodic_orbit", "poincare_map", "poincare_points",
    "Branch", "SpecialPoint", "ContinuationError", "ContinuationOptions", "ContinuationProblem",
    "continue_equilibria", "continue_cycles",
    "PoincareError", "PoincareResult", "classify", "poincare_section",
    "HopfCurve", "HopfCurveError", "HopfFold", "continue_hopf_curve",
]
