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

Modules: :mod:`~mtb_mbs.validation.checks` (Check, tolerances, metrics),
:mod:`~mtb_mbs.validation.cases` (part 1: variants and comparisons),
:mod:`~mtb_mbs.validation.chain` (part 2: the step-by-step chain),
:mod:`~mtb_mbs.validation.runner` (:func:`run_validation`,
:class:`ValidationReport`), :mod:`~mtb_mbs.validation.report` (tables,
report.md, validation.json, PNGs).
"""
from mtb_mbs.validation.checks import (TOL_EIG, TOL_FREQ_REL, TOL_HOPF_KMH, TOL_STEADY, TOL_TIME, Check,
                                       dense_reference, match_eigenvalues, rel_state_difference)
from mtb_mbs.validation.cases import (HOPF_VARIANTS, VARIANTS, ZETA, CaseData, Variant, compare_hopf,
                                      compare_point, compare_time)
from mtb_mbs.validation.chain import (CHAIN_STEPS, ChainResult, chain_steps, contact_stiffness_diagnostic,
                                      limit_cycle_comparison, run_chain)
from mtb_mbs.validation.runner import CHAIN_VARIANTS, ValidationReport, run_validation
from mtb_mbs.validation.report import format_chain, format_table, render_markdown, write_report

__all__ = [
    "TOL_EIG", "TOL_FREQ_REL", "TOL_HOPF_KMH", "TOL_STEADY", "TOL_TIME", "Check",
    "dense_reference", "match_eigenvalues", "rel_state_difference",
    "HOPF_VARIANTS", "VARIANTS", "ZETA", "CaseData", "Variant", "compare_hopf", "compare_point",
    "compare_time",
    "CHAIN_STEPS", "ChainResult", "chain_steps", "contact_stiffness_diagnostic",
    "limit_cycle_comparison", "run_chain",
    "CHAIN_VARIANTS", "ValidationReport", "run_validation",
    "format_chain", "format_table", "render_markdown", "write_report",
]
