"""The Exudyn multibody model of the brake frame (MODEL §1-5, issue 3-5).

* :mod:`~mtb_mbs.mbs.assembly` — the full model: four rigid corner magnets,
  flexible frame (influence coefficients or beams), one friction contact per
  brake element, fluxes as ODE1 states, coupled by user-function loads that
  call :mod:`mtb_mbs.model.core` (:func:`build_model`, :class:`MbsModel`,
  :class:`Drive`).
* :mod:`~mtb_mbs.mbs.reduced_configs` — the reduced models (minimal, brake
  frame, corner) assembled as reduced configurations of the Exudyn model
  (:class:`ExudynReduced`, :func:`config_from_reduced`, :func:`config_corners`).
* :mod:`~mtb_mbs.mbs.full_rhs` — :class:`FullModel`: the full model's plain
  right-hand side ẋ = f(x, v_v, u_B) (28 states) and its exact Jacobian, no
  Exudyn, from the assembly's own core and matrices.
* :mod:`~mtb_mbs.mbs.linearize` — quasi-steady states, exact Jacobian and
  eigenvalues of the full model (``linearize.linearize``,
  ``linearize.velocity_sweep``); ``AssembledRHS`` evaluates the ASSEMBLED system.
* :mod:`~mtb_mbs.mbs.simulate` — time simulation of a scenario
  (:func:`run`, :class:`SimulationResult`, :class:`SimulationDiverged`).

The submodules ``linearize`` and ``simulate`` are not shadowed by functions of
the same name: import ``from mtb_mbs.mbs.linearize import linearize``.
"""
from mtb_mbs.mbs.assembly import Drive, MbsModel, ModelOptions, build_model
from mtb_mbs.mbs.reduced_configs import (ConfigError, ExudynReduced, ReducedConfig, config_corners,
                                         config_from_reduced, exudyn_of)
from mtb_mbs.mbs.full_rhs import FullModel, SteadyStateError
from mtb_mbs.mbs.linearize import AssembledRHS, Linearization, quasi_steady_state
from mtb_mbs.mbs.simulate import SimulationDiverged, SimulationResult, run

__all__ = [
    "Drive", "MbsModel", "ModelOptions", "build_model",
    "ConfigError", "ExudynReduced", "ReducedConfig", "config_corners", "config_from_reduced", "exudyn_of",
    "FullModel", "SteadyStateError",
    "AssembledRHS", "Linearization", "quasi_steady_state",
    "SimulationDiverged", "SimulationResult", "run",
]
