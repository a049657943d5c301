"""Design-variant studies: linear stability (and optionally a time simulation)
of many parameter variants over a velocity range, resumable, with a summary.

A study file (TOML)::

    [study]
    name = "beam_stiffness"
    description = "..."
    model = "frame"                 # "minimal" | "frame" | "corner" | "full" (Exudyn, flux states)
    velocities_kmh = {from = 150.0, to = 1.0, n = 60}   # or a list [100.0, 50.0, ...]
    base_scenario = "critical_braking"                 # optional: its [params] are the base
    simulate = "critical_braking"                      # optional: time simulation per variant
    model_options = {motional_eddy = true}             # optional: passed to reduced.make_model
                                    # (friction.lateral of the parameters sets lateral_friction)

    [params]                        # overrides of the base, dotted keys
    damping.modal_damping_ratio = 0.005

    [[variant]]                     # either a list of variants ...
    name = "stiff"
    frame.track_rod.I_m4 = 5.0e-7
    simulate = false                # optional per variant: a scenario, or false (none)

    [grid]                          # ... or a cartesian product of lists per dotted key
    frame.track_rod.I_m4 = [1.5e-7, 2.82e-7, 5.0e-7]
    elements.n_e = [3, 5, 7, 9]

A simulated scenario keeps its manoeuvre and solver but runs with the
variant's parameters (base + overrides), not with its own [params]: set
``base_scenario`` to the same scenario to keep its assumptions.

Every variant's parameters are validated by ``mtb_mbs.model.params.params_from_dict``
(the owners' ranges) BEFORE anything runs; bad input raises ParameterError
naming the study file and the key.

Per variant (``run_study``): quasi-steady states and eigenvalues over the
velocities (reduced models: ``mtb_mbs.stability.velocity_sweep`` and
``find_hopf_points`` (Brent-refined); full model: ``mtb_mbs.mbs.linearize.velocity_sweep``,
28 states incl. the fluxes, Hopf points at the sign changes of Re λ_crit
between grid points refined by Brent's method), the frame mode and the attraction from
``mtb_mbs.model.derived``, and optionally ``mtb_mbs.mbs.simulate.run`` of a scenario
with the variant's parameters (summary by ``mtb_mbs.report.results.summarize``).
Each result goes atomically to ``out_dir/variants/<name>-<params_hash>.json``
as soon as it is finished; a rerun loads finished variants whose parameter
hash and study settings match, and recomputes missing or damaged files.

Modules: :mod:`~mtb_mbs.studies.spec` (study files: parsing and validation,
:class:`Study`, :class:`Variant`, :func:`load_study`),
:mod:`~mtb_mbs.studies.runner` (:func:`run_study`: per-variant computation,
atomic result files, resume), :mod:`~mtb_mbs.studies.summary`
(:class:`StudyResult`, summary.csv/summary.json rows, stability maps and plots).
"""
from mtb_mbs.studies.spec import MODELS, Study, Variant, load_study, safe_name, study_from_dict
from mtb_mbs.studies.runner import frame_pair, run_study, unstable_ranges
from mtb_mbs.studies.summary import StudyResult, summary_row, write_plots

__all__ = ["MODELS", "Study", "Variant", "load_study", "safe_name", "study_from_dict",
           "frame_pair", "run_study", "unstable_ranges", "StudyResult", "summary_row", "write_plots"]
