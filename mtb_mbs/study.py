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
"""
from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import itertools
import json
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from mtb_mbs.model.params import (BrakeParams, ParameterError, params_from_dict, params_hash,
                            read_toml)

KMH = 1.0 / 3.6
MODELS = ("minimal", "frame", "corner", "full")
STUDY_KEYS = ("name", "description", "model", "velocities_kmh", "base_scenario", "simulate",
              "model_options")
TOP_KEYS = ("study", "params", "variant", "grid")
FORMAT = 2                      # version of the variant result files
V_MAX_KMH = 400.0
N_V_MAX = 2000
HOPF_TOL_KMH = 0.01             # Hopf points of the full model refined to this (Brent)


# ---------------------------------------------------------------------------
# study definition


@dataclass(frozen=True)
class Variant:
    name: str
    overrides: dict            # dotted key -> value (relative to the study's base)
    params: BrakeParams
    params_hash: str
    simulate: str | bool | None = None   # scenario path, False (no simulation) or None (the study's)

    @property
    def file_stem(self) -> str:
        return f"{safe_name(self.name)}-{self.params_hash}"


@dataclass(frozen=True)
class Study:
    name: str
    path: str
    description: str
    model: str
    model_options: dict
    velocities_kmh: tuple      # descending (braking direction)
    base_scenario: str | None
    simulate: str | None       # scenario path (resolved) or None
    base_params: BrakeParams
    base_overrides: dict
    variants: tuple            # of Variant
    grid: dict = field(default_factory=dict)   # dotted key -> list of values ({} for [[variant]])
    notes: tuple = ()          # warnings about the study (e.g. a varied key the model ignores)

    @property
    def varied_keys(self) -> list[str]:
        if self.grid:
            return list(self.grid)
        keys: list[str] = []
        for v in self.variants:
            keys += [k for k in v.overrides if k not in keys]
        return keys

    def simulation_of(self, variant: Variant | None) -> str | None:
        """Scenario path simulated for this variant (its own `simulate` key, else the study's)."""
        if variant is not None and variant.simulate is not None:
            return variant.simulate or None
        return self.simulate

    @property
    def any_simulation(self) -> bool:
        return any(self.simulation_of(v) for v in self.variants)

    def settings(self, variant: Variant | None = None) -> dict:
        """Everything besides the parameters that determines a variant's result."""
        path = self.simulation_of(variant)
        return {"format": FORMAT, "model": self.model, "model_options": dict(self.model_options),
                "velocities_kmh": [float(v) for v in self.velocities_kmh],
                "simulate": None if path is None else _scenario_settings(path)}

    def settings_hash(self, variant: Variant | None = None) -> str:
        text = json.dumps(self.settings(variant), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _scenario_settings(path: str) -> dict:
    """The parts of a scenario that enter a simulation (its [params] are replaced by the variant's)."""
    from mtb_mbs.model.scenario import load_scenario

    sc = load_scenario(path)
    return {"manoeuvre": dataclasses.asdict(sc.manoeuvre), "solver": dataclasses.asdict(sc.solver),
            "model": dataclasses.asdict(sc.model), "name": sc.name}


def safe_name(name: str) -> str:
    """File-system safe variant name."""
    return re.sub(r"[^A-Za-z0-9._=+-]+", "_", name).strip("_") or "variant"


def _flatten(table: Mapping, prefix: str = "") -> dict:
    """{"frame": {"track_rod": {"I_m4": 1}}} -> {"frame.track_rod.I_m4": 1} (friction.custom stays a table)."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping) and k != "custom":
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _fmt_value(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _short_keys(keys: list[str]) -> dict:
    """Shortest unique dotted suffix of every key (for grid variant names)."""
    out = {}
    for k in keys:
        parts = k.split(".")
        for n in range(1, len(parts) + 1):
            suf = ".".join(parts[-n:])
            if sum(1 for o in keys if o == suf or o.endswith("." + suf)) == 1:
                out[k] = suf
                break
        else:
            out[k] = k
    return out


def _resolve_scenario(value, key: str, src: str, folder: Path) -> str:
    from mtb_mbs.model.scenario import resolve_path

    if not isinstance(value, str) or not value:
        raise ParameterError(f"{src}: study.{key} = {value!r}: must be a scenario name or file path")
    cand = folder / value
    if cand.is_file():
        return str(cand)
    try:
        return str(resolve_path(value))
    except ParameterError as exc:
        raise ParameterError(f"{src}: study.{key} = {value!r}: {exc}") from None


def _velocities(value, src: str) -> tuple:
    where = f"{src}: study.velocities_kmh"
    if isinstance(value, Mapping):
        unknown = set(value) - {"from", "to", "n"}
        if unknown or set(value) != {"from", "to", "n"}:
            raise ParameterError(f"{where} = {dict(value)!r}: must be a table with exactly the keys "
                                 "from, to, n (or a list of velocities)")
        for k in ("from", "to"):
            x = value[k]
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not (0 < x <= V_MAX_KMH):
                raise ParameterError(f"{where}.{k} = {x!r}: must be a number in (0, {V_MAX_KMH:g}] km/h")
        n = value["n"]
        if isinstance(n, bool) or not isinstance(n, int) or not (2 <= n <= N_V_MAX):
            raise ParameterError(f"{where}.n = {n!r}: must be an integer in [2, {N_V_MAX}]")
        if value["from"] == value["to"]:
            raise ParameterError(f"{where}: from = to = {value['from']!r}: the range is empty")
        v = np.linspace(float(value["from"]), float(value["to"]), n)
    elif isinstance(value, list):
        if not value or len(value) > N_V_MAX:
            raise ParameterError(f"{where}: the list must hold 1 to {N_V_MAX} velocities")
        for x in value:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not (0 < x <= V_MAX_KMH):
                raise ParameterError(f"{where}: element {x!r} must be a number in (0, {V_MAX_KMH:g}] km/h")
        v = np.unique(np.asarray(value, float))
    else:
        raise ParameterError(f"{where} = {value!r}: must be a table {{from, to, n}} or a list of km/h")
    return tuple(float(x) for x in sorted(v, reverse=True))


def _check_model_options(model: str, opts, base: BrakeParams, src: str) -> dict:
    if not isinstance(opts, Mapping):
        raise ParameterError(f"{src}: study.model_options = {opts!r}: must be a table")
    opts = dict(opts)
    if model == "full":
        if opts:
            raise ParameterError(f"{src}: study.model_options: the full model takes no options "
                                 "(use [params] friction.lateral etc.)")
        return opts
    if "lateral_friction" in opts:
        raise ParameterError(f"{src}: study.model_options.lateral_friction: set the parameter "
                             "friction.lateral in [params] or a variant instead")
    for k, v in opts.items():
        if not isinstance(v, (bool, int, float)):
            raise ParameterError(f"{src}: study.model_options.{k} = {v!r}: must be true/false or a number")
    from mtb_mbs.reduced import ModelError, make_model

    try:
        make_model(model, base, **opts)
    except ModelError as exc:
        raise ParameterError(f"{src}: study.model_options: {exc}") from None
    return opts


def study_from_dict(table: Mapping, source: str = "study", folder: Path | None = None) -> Study:
    """Validate a study table (see module docstring); every variant is resolved here."""
    src = source
    folder = Path(".") if folder is None else Path(folder)
    for k in table:
        if k not in TOP_KEYS:
            raise ParameterError(f"{src}: unknown top-level key '{k}'; allowed: {', '.join(TOP_KEYS)}")
    st = table.get("study")
    if not isinstance(st, Mapping):
        raise ParameterError(f"{src}: missing [study] table (keys: {', '.join(STUDY_KEYS)})")
    for k in st:
        if k not in STUDY_KEYS:
            raise ParameterError(f"{src}: unknown key 'study.{k}'; allowed: {', '.join(STUDY_KEYS)}")
    name = st.get("name", Path(source).stem)
    desc = st.get("description", "")
    for k, v in (("name", name), ("description", desc)):
        if not isinstance(v, str):
            raise ParameterError(f"{src}: study.{k} = {v!r}: must be a string")
    model = st.get("model", "frame")
    if model not in MODELS:
        raise ParameterError(f"{src}: study.model = {model!r}: must be one of {', '.join(MODELS)}")
    if "velocities_kmh" not in st:
        raise ParameterError(f"{src}: study.velocities_kmh is required ({{from, to, n}} or a list)")
    vel = _velocities(st["velocities_kmh"], src)

    base_scn = None
    base = BrakeParams()
    if "base_scenario" in st:
        from mtb_mbs.model.scenario import load_scenario

        base_scn = _resolve_scenario(st["base_scenario"], "base_scenario", src, folder)
        base = load_scenario(base_scn).params
    sim = None
    if "simulate" in st:
        from mtb_mbs.model.scenario import load_scenario

        sim = _resolve_scenario(st["simulate"], "simulate", src, folder)
        load_scenario(sim)  # validate now
    base_over = table.get("params", {})
    if not isinstance(base_over, Mapping):
        raise ParameterError(f"{src}: [params] must be a table of parameter overrides")
    base_over = _flatten(base_over)
    base = params_from_dict(base_over, source=f"{src}: [params]", base=base)
    opts = _check_model_options(model, st.get("model_options", {}), base, src)

    has_var, has_grid = "variant" in table, "grid" in table
    if has_var == has_grid:
        raise ParameterError(f"{src}: give either [[variant]] tables or a [grid] table (exactly one)")
    from mtb_mbs.model.scenario import load_scenario

    raw: list[tuple[str, dict]] = []
    var_sim: dict = {}
    grid: dict = {}
    if has_var:
        vl = table["variant"]
        if not isinstance(vl, list) or not vl or not all(isinstance(x, Mapping) for x in vl):
            raise ParameterError(f"{src}: 'variant' must be an array of tables ([[variant]])")
        for i, vt in enumerate(vl):
            vt = dict(vt)
            vname = vt.pop("name", None)
            if not isinstance(vname, str) or not vname.strip():
                raise ParameterError(f"{src}: variant #{i + 1}: key 'name' (a non-empty string) is required")
            if "simulate" in vt:
                vs = vt.pop("simulate")
                if vs is False:
                    var_sim[vname] = False
                elif vs is True:
                    raise ParameterError(f"{src}: variant '{vname}': key 'simulate' = true: give a scenario "
                                         "name or file (or false for no simulation)")
                else:
                    var_sim[vname] = _resolve_scenario(vs, "simulate", f"{src}: variant '{vname}'", folder)
                    load_scenario(var_sim[vname])
            raw.append((vname, _flatten(vt)))
    else:
        g = table["grid"]
        if not isinstance(g, Mapping) or not g:
            raise ParameterError(f"{src}: [grid] must be a non-empty table of lists per dotted key")
        grid = _flatten(g)
        for k, vals in grid.items():
            if not isinstance(vals, list) or not vals:
                raise ParameterError(f"{src}: grid key '{k}' = {vals!r}: must be a non-empty list of values")
        short = _short_keys(list(grid))
        for combo in itertools.product(*grid.values()):
            ov = dict(zip(grid, combo))
            raw.append(("_".join(f"{short[k]}={_fmt_value(v)}" for k, v in ov.items()), ov))
    names = [n for n, _ in raw]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"{src}: duplicate variant name(s): {', '.join(dup)}")
    stems = [safe_name(n) for n in names]
    if len(set(stems)) != len(stems):
        raise ParameterError(f"{src}: variant names collide after making them file-safe: {', '.join(names)}")
    variants = []
    for vname, ov in raw:
        p = params_from_dict(ov, source=f"{src}: variant '{vname}'", base=base)
        variants.append(Variant(name=vname, overrides=ov, params=p, params_hash=params_hash(p),
                                simulate=var_sim.get(vname)))
    st = Study(name=name, path=str(source), description=desc, model=model, model_options=opts,
               velocities_kmh=vel, base_scenario=base_scn, simulate=sim, base_params=base,
               base_overrides=base_over, variants=tuple(variants), grid=grid)
    return dataclasses.replace(st, notes=tuple(_notes(st)))


_MOTIONAL_KEYS = ("magnet.Rv_inf_per_H", "magnet.v_e_m_per_s", "magnet.lead_decay")


def _notes(st: Study) -> list[str]:
    """Varied keys that the chosen model does not see (its linear analysis ignores them)."""
    notes = []
    keys = st.varied_keys
    if st.model in ("minimal", "frame") and not st.model_options.get("motional_eddy", False):
        for k in keys:
            if k in _MOTIONAL_KEYS:
                notes.append(f"{k} is varied but the {st.model} model has no motional eddy MMF "
                             "(set model_options = {motional_eddy = true}, or use model 'corner'/'full')")
    if st.model == "minimal" and "friction.lateral" in keys:
        notes.append("friction.lateral is varied but the minimal model has x friction only")
    if st.model in ("minimal", "frame", "corner"):
        for k in keys:
            if k.startswith("elements.") and st.model != "corner":
                notes.append(f"{k} is varied: the {st.model} model condenses all elements into one "
                             "contact point (only attraction, areas and the pivot change)")
                break
    return notes


def load_study(path: str | Path) -> Study:
    """Read and validate a study TOML file (ParameterError naming the file and the key)."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{path}: no such study file (see studies/*.toml)")
    table = read_toml(path)
    return study_from_dict(table, source=str(path), folder=path.parent)


# ---------------------------------------------------------------------------
# per-variant computation


def unstable_ranges(v_kmh, re) -> list[list[float]]:
    """Velocity intervals [v_low, v_high] (km/h) with Re λ > 0; ends interpolated linearly."""
    v = np.asarray(v_kmh, float)
    r = np.asarray(re, float)
    order = np.argsort(v)
    v, r = v[order], r[order]
    out = []
    start = None
    for j in range(len(v)):
        if r[j] > 0 and start is None:
            start = v[0] if j == 0 else v[j - 1] + (v[j] - v[j - 1]) * (-r[j - 1]) / (r[j] - r[j - 1])
        if r[j] <= 0 and start is not None:
            end = v[j - 1] + (v[j] - v[j - 1]) * (-r[j - 1]) / (r[j] - r[j - 1])
            out.append([float(start), float(end)])
            start = None
    if start is not None:
        out.append([float(start), float(v[-1])])
    return out


def _interp_hopf(v_kmh, crit_re, crit_f) -> list[dict]:
    """Sign changes of Re λ_crit along a descending velocity grid, linearly interpolated."""
    pts = []
    for j in range(len(v_kmh) - 1):
        a, b = crit_re[j], crit_re[j + 1]
        if not (np.isfinite(a) and np.isfinite(b)) or a == 0 or np.sign(a) == np.sign(b):
            continue
        s = a / (a - b)
        pts.append({"v_kmh": float(v_kmh[j] + s * (v_kmh[j + 1] - v_kmh[j])),
                    "freq_hz": float(crit_f[j] + s * (crit_f[j + 1] - crit_f[j])),
                    "kind": "loss" if a < 0 < b else "regain", "_j": j})
    return pts


def _reduced_sweep(study: Study, p: BrakeParams) -> dict:
    from mtb_mbs.reduced import make_model
    from mtb_mbs.stability import find_hopf_points, velocity_sweep

    opts = dict(study.model_options)
    if study.model in ("frame", "corner"):     # the parameter set decides (friction.lateral)
        opts["lateral_friction"] = bool(p.friction.lateral)
    model = make_model(study.model, p, **opts)
    v = np.asarray(study.velocities_kmh) * KMH
    sw = velocity_sweep(model, v)
    hopf = find_hopf_points(model, sw) if len(v) > 1 else []
    if model.flux_index is None:       # frame: four fluxes, mean per magnet
        flux = np.abs(sw.x0[:, 8:12]).mean(axis=1)
    else:
        flux = np.abs(sw.x0[:, model.flux_index])
    return {"max_real": sw.max_real, "freq_hz": sw.freq_hz, "crit_real": sw.crit_real,
            "crit_freq_hz": sw.crit_freq_hz, "steady_flux_Wb": flux,
            "hopf": [h.as_dict() for h in hopf], "eigvals": np.asarray(sw.eigvals)}


def _full_sweep(study: Study, p: BrakeParams) -> dict:
    from scipy.optimize import brentq

    from mtb_mbs.mbs import linearize as lin
    from mtb_mbs.mbs.assembly import Drive, build_model

    v = np.asarray(study.velocities_kmh) * KMH
    model = build_model(p, Drive(v0_m_s=float(v[0]), u_on_V=float(p.supply.u_B_V)))
    ls = lin.velocity_sweep(model, v, float(p.supply.u_B_V))
    ev0 = np.array([l.eigenvalues[0] for l in ls])
    crit = np.array([l.critical for l in ls])
    out = {"max_real": ev0.real, "freq_hz": np.abs(ev0.imag) / (2 * np.pi), "crit_real": crit.real,
           "crit_freq_hz": np.array([l.critical_frequency_hz for l in ls]),
           "steady_flux_Wb": np.array([np.abs(l.x0[24:28]).mean() for l in ls]),
           "eigvals": np.array([l.eigenvalues for l in ls])}
    out["hopf"] = _interp_hopf(np.asarray(study.velocities_kmh), out["crit_real"], out["crit_freq_hz"])
    u = float(p.supply.u_B_V)
    for h in out["hopf"]:       # refine by Brent's method, as stability.find_hopf_points does
        j = h.pop("_j")
        g = lambda vv: lin.linearize(model, vv, u, ls[j].x0).critical.real  # noqa: E731
        try:
            vh = brentq(g, v[j + 1], v[j], xtol=0.2 * HOPF_TOL_KMH * KMH)
            lh = lin.linearize(model, vh, u, ls[j].x0)
        except (RuntimeError, ValueError):
            continue                # keep the interpolated point
        h.update(v_kmh=float(vh / KMH), freq_hz=float(lh.critical_frequency_hz))
    return out


def _simulate(study: Study, variant: Variant) -> dict:
    from mtb_mbs.report.results import summarize
    from mtb_mbs.model.scenario import load_scenario
    from mtb_mbs.mbs.simulate import run

    sc = load_scenario(study.simulation_of(variant))
    sc = dataclasses.replace(sc, params=variant.params, name=f"{sc.name}[{variant.name}]",
                             params_overrides={**study.base_overrides, **variant.overrides})
    t0 = time.perf_counter()
    res = run(sc, progress=False)
    s = summarize(res, res.rows)
    keys = ("dominant_frequency_hz", "max_corner_yaw_amplitude_rad", "vibrations_grow",
            "vibration_onset_velocity_kmh", "pad_force_max_oscillation_amplitude_N", "real_time_factor",
            "linearly_unstable_velocities_kmh")
    out = {k: s.get(k) for k in keys}
    out["scenario"] = sc.name
    out["wall_s"] = time.perf_counter() - t0
    return out


def frame_pair(eigvals, f_mode_hz: float):
    """Per velocity the eigenvalue (Im > 0) nearest in frequency to the frame mode:
    (Re [1/s], f [Hz]) arrays; tracks the 28 Hz pair when another pair is critical."""
    re, fr = [], []
    for row in np.atleast_2d(eigvals):
        osc = row[row.imag > 1e-6]
        if osc.size == 0:
            re.append(np.nan); fr.append(np.nan)
            continue
        f = osc.imag / (2 * np.pi)
        k = int(np.argmin(np.abs(f - f_mode_hz)))
        re.append(float(osc[k].real)); fr.append(float(f[k]))
    return np.array(re), np.array(fr)


def _nan_to_none(a) -> list:
    return [None if not np.isfinite(x) else float(x) for x in np.asarray(a, float)]


def _compute_variant(study: Study, variant: Variant) -> dict:
    """All results of one variant as a JSON-able dict (see run_study)."""
    from mtb_mbs.model.derived import derived

    t0 = time.perf_counter()
    p = variant.params
    d = derived(p)
    res: dict[str, Any] = {
        "format": FORMAT, "name": variant.name, "overrides": variant.overrides,
        "params_hash": variant.params_hash, "settings_hash": study.settings_hash(variant),
        "model": study.model,
        "frame_mode_hz": float(d["second_asymmetric_mode_hz"]),
        "attraction_per_magnet_kN": float(np.mean(d["attraction_per_magnet_kN"])),
        "flux_drop_100kmh": float(d["flux_drop_100kmh"]),
        "v_kmh": list(study.velocities_kmh),
    }
    try:
        sw = _full_sweep(study, p) if study.model == "full" else _reduced_sweep(study, p)
    except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
        # a failed steady state is a result of this variant, not of the study
        res.update({"status": "error", "error": f"{type(exc).__name__}: {exc}"})
        sw = None
    if sw is not None:
        mr = np.asarray(sw["max_real"], float)
        j = int(np.nanargmax(mr))
        res.update({
            "status": "ok",
            "max_real": _nan_to_none(mr), "freq_hz": _nan_to_none(sw["freq_hz"]),
            "crit_real": _nan_to_none(sw["crit_real"]), "crit_freq_hz": _nan_to_none(sw["crit_freq_hz"]),
            "steady_flux_Wb": _nan_to_none(sw["steady_flux_Wb"]),
            "hopf": sw["hopf"],
            "max_real_overall": float(mr[j]), "v_at_max_real_kmh": float(study.velocities_kmh[j]),
            "freq_at_max_real_hz": float(sw["freq_hz"][j]),
            "unstable_ranges_kmh": unstable_ranges(study.velocities_kmh, mr),
        })
        fre, ffr = frame_pair(sw["eigvals"], res["frame_mode_hz"])
        fh = _interp_hopf(np.asarray(study.velocities_kmh), fre, ffr)
        for h in fh:
            h.pop("_j")
        res.update({"frame_pair_real": _nan_to_none(fre), "frame_pair_freq_hz": _nan_to_none(ffr),
                    "frame_pair_hopf": fh})
        top = np.asarray(sw["eigvals"])[:, :8]
        res["eigenvalues_top8"] = [[[float(z.real), float(z.imag)] for z in row] for row in top]
    if study.simulation_of(variant) is not None and res["status"] == "ok":
        res["simulation"] = _simulate(study, variant)
    res["wall_s"] = time.perf_counter() - t0
    res["complete"] = True
    return res


def _load_variant(path: Path, study: Study, variant: Variant) -> dict | None:
    """A finished result file of this variant, or None (missing, damaged or stale)."""
    settings_hash = study.settings_hash(variant)
    try:
        r = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    ok = (isinstance(r, dict) and r.get("complete") is True and r.get("format") == FORMAT
          and r.get("params_hash") == variant.params_hash and r.get("settings_hash") == settings_hash
          and r.get("name") == variant.name and r.get("status") == "ok"   # failed ones are retried
          and isinstance(r.get("max_real"), list))
    return r if ok else None


# ---------------------------------------------------------------------------
# study run


@dataclass
class StudyResult:
    study: Study
    out_dir: Path
    variants: list                 # result dicts, in the study's order
    computed: list                 # names computed in this run
    loaded: list                   # names loaded from finished files
    rows: list                     # summary rows
    files: list = field(default_factory=list)
    wall_s: float = 0.0


def summary_row(study: Study, r: dict) -> dict:
    """One row of summary.csv/summary.json."""
    sim = r.get("simulation") or {}
    row = {
        "name": r["name"],
        "changed": "; ".join(f"{k}={_fmt_value(v)}" for k, v in r["overrides"].items()),
        **{k: r["overrides"].get(k) for k in study.varied_keys},
        "status": r.get("status"),
        "frame_mode_hz": r["frame_mode_hz"],
        "attraction_per_magnet_kN": r["attraction_per_magnet_kN"],
        "max_real_per_s": r.get("max_real_overall"),
        "v_at_max_real_kmh": r.get("v_at_max_real_kmh"),
        "freq_at_max_real_hz": r.get("freq_at_max_real_hz"),
        "stable": None if r.get("status") != "ok" else bool(r["max_real_overall"] < 0),
        "hopf_v_kmh": [h["v_kmh"] for h in r.get("hopf", [])],
        "hopf_freq_hz": [h["freq_hz"] for h in r.get("hopf", [])],
        "unstable_ranges_kmh": r.get("unstable_ranges_kmh", []),
        "frame_pair_max_real_per_s": (None if not r.get("frame_pair_real") else
                                      max((x for x in r["frame_pair_real"] if x is not None), default=None)),
        "frame_pair_hopf_v_kmh": [h["v_kmh"] for h in r.get("frame_pair_hopf", [])],
        "params_hash": r["params_hash"],
        "wall_s": r.get("wall_s"),
    }
    if study.any_simulation:
        row.update({"sim_dominant_frequency_hz": sim.get("dominant_frequency_hz"),
                    "sim_max_yaw_amplitude_rad": sim.get("max_corner_yaw_amplitude_rad"),
                    "sim_vibrations_grow": sim.get("vibrations_grow")})
    if r.get("status") == "error":
        row["error"] = r.get("error")
    return row


def _csv_text(rows: list[dict]) -> str:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        out = {}
        for k in keys:
            v = r.get(k)
            if isinstance(v, list):
                v = ";".join("-".join(f"{x:.4g}" for x in e) if isinstance(e, list) else f"{e:.4g}" for e in v)
            elif isinstance(v, float):
                v = f"{v:.6g}"
            out[k] = "" if v is None else v
        w.writerow(out)
    return buf.getvalue()


def run_study(study: Study | str | Path, out_dir: str | Path, *, progress: bool = True,
              force: bool = False, plots: bool = True, jobs: int = 1) -> StudyResult:
    """Compute every variant (or load its finished result), then write the summary and plots.

    out_dir/variants/<name>-<params_hash>.json per variant (atomic, written as
    soon as the variant is done), out_dir/summary.csv, summary.json and PNGs.
    ``force`` recomputes every variant; ``jobs`` > 1 computes variants in that
    many worker processes.
    """
    from tqdm import tqdm

    from mtb_mbs.report.results import atomic_write_text, write_json

    st = study if isinstance(study, Study) else load_study(study)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"jobs = {jobs!r}: must be an integer >= 1")
    out = Path(out_dir)
    vdir = out / "variants"
    vdir.mkdir(parents=True, exist_ok=True)
    sh = st.settings_hash()
    t0 = time.perf_counter()
    done: dict[str, dict] = {}
    computed, loaded, todo = [], [], []
    for var in st.variants:
        r = None if force else _load_variant(vdir / f"{var.file_stem}.json", st, var)
        if r is None:
            todo.append(var)
        else:
            done[var.name] = r
            loaded.append(var.name)
    bar = tqdm(total=len(st.variants), initial=len(loaded), desc=f"study {st.name}", unit="variant",
               disable=not progress)

    def finish(var, r):
        atomic_write_text(vdir / f"{var.file_stem}.json", json.dumps(r, indent=1, default=str) + "\n")
        done[var.name] = r
        computed.append(var.name)
        bar.set_postfix_str(var.name, refresh=False)
        bar.update(1)

    if jobs == 1 or len(todo) <= 1:
        for var in todo:
            finish(var, _compute_variant(st, var))
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=min(jobs, len(todo))) as pool:
            futs = {pool.submit(_compute_variant, st, var): var for var in todo}
            for fut in as_completed(futs):
                finish(futs[fut], fut.result())
    bar.close()
    results = [done[v.name] for v in st.variants]
    rows = [summary_row(st, r) for r in results]
    res = StudyResult(study=st, out_dir=out, variants=results, computed=computed, loaded=loaded,
                      rows=rows, wall_s=time.perf_counter() - t0)
    files = [out / "summary.csv", out / "summary.json"]
    if plots:
        files += write_plots(res)
    atomic_write_text(out / "summary.csv", _csv_text(rows))
    write_json(out / "summary.json", {
        "study": {"name": st.name, "path": st.path, "description": st.description, **st.settings(),
                  "base_scenario": st.base_scenario, "base_overrides": st.base_overrides,
                  "varied_keys": st.varied_keys, "grid": st.grid, "settings_hash": sh,
                  "notes": list(st.notes)},
        "variants": rows, "computed": computed, "loaded": loaded,
        "files": [str(f) for f in files], "wall_s": res.wall_s})
    res.files = files
    return res


# ---------------------------------------------------------------------------
# plots


def _axis_values(vals: list):
    """Numeric positions for a parameter axis: the values if all numeric, else indexes."""
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
        return np.asarray(vals, float), None
    return np.arange(len(vals), dtype=float), [str(x) for x in vals]


def _is_log(x: np.ndarray) -> bool:
    return bool(np.all(x > 0) and x.max() / x.min() > 20)


def write_plots(res: StudyResult) -> list[Path]:
    """max Re λ over velocity, the stability map and the frame mode vs the varied parameter."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    from mtb_mbs.report.results import atomic_write_bytes

    st = res.study
    ok = [r for r in res.variants if r.get("status") == "ok"]
    files = []

    def save(fig, name):
        buf = io.BytesIO()
        fig.tight_layout()
        fig.savefig(buf, format="png", dpi=110)
        plt.close(fig)
        files.append(atomic_write_bytes(res.out_dir / name, buf.getvalue()))

    v = np.asarray(st.velocities_kmh)
    # 1. max Re λ over velocity
    fig, ax = plt.subplots(figsize=(8, 5))
    for r in ok:
        ax.plot(v, np.array(r["max_real"], float), label=r["name"], lw=1.2)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("v_v [km/h]")
    ax.set_ylabel("max Re λ [1/s]")
    ax.set_title(f"study {st.name}: {st.model} model")
    if len(ok) <= 16:
        ax.legend(fontsize=7)
    save(fig, "max_real_vs_velocity.png")

    # 2. stability map
    keys = list(st.grid) if st.grid else []
    M = np.array([r["max_real"] for r in ok], float) if ok else np.zeros((0, len(v)))
    if ok and len(keys) <= 1:
        if keys:
            vals = st.grid[keys[0]]
            lab = keys[0]
            rows = sorted(ok, key=lambda r: vals.index(r["overrides"][keys[0]]))
            vals = [r["overrides"][keys[0]] for r in rows]
        else:
            rows, vals, lab = ok, [r["name"] for r in ok], "variant"
        y, ticks = _axis_values(vals)
        Z = np.array([r["max_real"] for r in rows], float)
        fig, ax = plt.subplots(figsize=(8, 4.5))
        vmax = max(float(np.nanmax(np.abs(Z))), 1e-9)
        norm = TwoSlopeNorm(vcenter=0.0, vmin=min(float(np.nanmin(Z)), -1e-9 * vmax) ,
                            vmax=max(float(np.nanmax(Z)), 1e-9 * vmax))
        if len(y) > 1 and ticks is None and np.all(np.diff(y) > 0):
            pc = ax.pcolormesh(v, y, Z, cmap="coolwarm", norm=norm, shading="nearest")
            if np.nanmin(Z) < 0 < np.nanmax(Z) and len(v) > 1:
                ax.contour(v, y, Z, levels=[0.0], colors="k", linewidths=1.5)
            if _is_log(y):
                ax.set_yscale("log")
            if len(y) <= 12:
                ax.set_yticks(y)
                ax.set_yticklabels([_fmt_value(x) for x in vals], fontsize=7)
        else:                       # categorical axis: no contour across categories
            pc = ax.pcolormesh(v, y, Z, cmap="coolwarm", norm=norm, shading="nearest")
            for r, yy in zip(rows, y):
                for lo, hi in r.get("unstable_ranges_kmh", []):
                    ax.plot([lo, hi], [yy, yy], "k-", lw=2)
            ax.set_yticks(y)
            ax.set_yticklabels(ticks if ticks is not None else [_fmt_value(x) for x in vals], fontsize=7)
        fig.colorbar(pc, ax=ax, label="max Re λ [1/s]")
        ax.set_xlabel("v_v [km/h]")
        ax.set_ylabel(lab)
        ax.set_title(f"stability map ({st.model} model), black: Re λ = 0"
                     + (" (unstable ranges)" if ticks is not None or not (len(y) > 1) else ""))
        save(fig, "stability_map.png")
    elif ok:
        k1, k2 = keys[0], keys[1]
        a1, t1 = _axis_values(st.grid[k1])
        a2, t2 = _axis_values(st.grid[k2])
        W = np.full((len(a2), len(a1)), np.nan)
        for r in ok:
            i = st.grid[k1].index(r["overrides"][k1])
            j = st.grid[k2].index(r["overrides"][k2])
            W[j, i] = max(W[j, i], r["max_real_overall"]) if np.isfinite(W[j, i]) else r["max_real_overall"]
        fig, ax = plt.subplots(figsize=(7, 5))
        x1 = np.arange(len(a1)); x2 = np.arange(len(a2))
        vmax = max(float(np.nanmax(np.abs(W))), 1e-9)
        norm = TwoSlopeNorm(vcenter=0.0, vmin=min(float(np.nanmin(W)), -1e-9 * vmax),
                            vmax=max(float(np.nanmax(W)), 1e-9 * vmax))
        pc = ax.pcolormesh(x1, x2, W, cmap="coolwarm", norm=norm, shading="nearest")
        if (t1 is None and t2 is None and len(x1) > 1 and len(x2) > 1
                and np.nanmin(W) < 0 < np.nanmax(W)):
            ax.contour(x1, x2, W, levels=[0.0], colors="k", linewidths=1.5)
        for i in range(len(x1)):
            for j in range(len(x2)):
                if np.isfinite(W[j, i]):
                    ax.text(i, j, f"{W[j, i]:.2g}", ha="center", va="center", fontsize=7)
        ax.set_xticks(x1); ax.set_xticklabels(t1 or [_fmt_value(x) for x in st.grid[k1]], fontsize=7)
        ax.set_yticks(x2); ax.set_yticklabels(t2 or [_fmt_value(x) for x in st.grid[k2]], fontsize=7)
        ax.set_xlabel(k1); ax.set_ylabel(k2)
        extra = f" (max over {', '.join(keys[2:])})" if len(keys) > 2 else ""
        ax.set_title(f"worst Re λ over {v.min():g}–{v.max():g} km/h [1/s]{extra}")
        fig.colorbar(pc, ax=ax, label="max over velocity of max Re λ [1/s]")
        save(fig, "stability_map.png")

    # 3. frame mode vs the varied parameter
    allr = res.variants
    fig, ax = plt.subplots(figsize=(7, 4))
    if keys:
        k1 = keys[0]
        x, ticks = _axis_values(st.grid[k1])
        groups = {}
        for r in allr:
            rest = tuple((k, _fmt_value(r["overrides"][k])) for k in keys[1:])
            groups.setdefault(rest, {})[st.grid[k1].index(r["overrides"][k1])] = r["frame_mode_hz"]
        for rest, d in groups.items():
            idx = sorted(d)
            ax.plot(x[idx], [d[i] for i in idx], "o-",
                    label=", ".join(f"{k}={vv}" for k, vv in rest) or None)
        if ticks is not None:
            ax.set_xticks(x); ax.set_xticklabels(ticks, fontsize=7)
        elif _is_log(x):
            ax.set_xscale("log")
        ax.set_xlabel(k1)
        if len(groups) > 1 and len(groups) <= 12:
            ax.legend(fontsize=7)
    else:
        ax.bar(np.arange(len(allr)), [r["frame_mode_hz"] for r in allr])
        ax.set_xticks(np.arange(len(allr)))
        ax.set_xticklabels([r["name"] for r in allr], rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("second asymmetric frame mode [Hz]")
    ax.set_title("frame mode (magnets attracted)")
    save(fig, "frame_mode.png")
    return files
