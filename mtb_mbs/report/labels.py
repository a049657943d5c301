"""What a plot, a README or an animation says about the run it shows: the
scenario and every parameter override it ran with (issue 12: every plot's
title or footer names them)."""
from __future__ import annotations


def flat_overrides(overrides, prefix: str = "") -> dict:
    """Nested override tables (TOML dotted keys parse into tables) as {dotted.key: value}."""
    out = {}
    for k, v in (overrides or {}).items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flat_overrides(v, key + "."))
        else:
            out[key] = v
    return out


def _fmt(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def overrides_text(overrides) -> str:
    """'friction.lateral = false, damping.modal_damping_ratio = 0.002' or 'none (reference brake)'."""
    flat = flat_overrides(overrides)
    return ", ".join(f"{k} = {_fmt(v)}" for k, v in flat.items()) or "none (reference brake)"


def run_label(scenario_name: str, overrides, extra: str = "") -> str:
    """One footer line: scenario and every override (and e.g. command options)."""
    s = f"scenario {scenario_name}; overrides: {overrides_text(overrides)}"
    return s + (f"; {extra}" if extra else "")


def summary_label(summary: dict) -> str:
    """:func:`run_label` of a run's summary.json content."""
    sc = summary.get("scenario") if isinstance(summary.get("scenario"), dict) else {}
    return run_label(sc.get("name", "?"), sc.get("params_overrides"))
