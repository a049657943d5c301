"""`mtb-mbs run [SCENARIO] [-o DIR] [--no-animation]`: simulate a scenario, write the results directory."""
from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path


def register(subparsers) -> argparse.ArgumentParser:
    """Add the `run` subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        "run", help="simulate a scenario with the Exudyn frame model",
        description="Simulate a scenario (name in scenarios/ or a TOML path; default reference_braking) "
                    "and write timeseries.npz/.csv, params.json, summary.json and PNG plots.")
    p.add_argument("scenario", nargs="?", default=None, help="scenario name or path (default: reference_braking)")
    p.add_argument("-o", "--output", default=None, help="results directory (default: results/<scenario>)")
    p.add_argument("--no-animation", action="store_true", help="do not export the 3D animation")
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)
    return p


def cmd_run(args) -> int:
    from mtb_mbs.model.params import ParameterError
    from mtb_mbs.report.results import write_results
    from mtb_mbs.model.scenario import load_scenario
    from mtb_mbs.mbs.simulate import SimulationDiverged, run

    try:
        sc = load_scenario(args.scenario)
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.output) if args.output else Path("results") / sc.name
    try:
        res = run(sc, progress=not args.quiet)
    except SimulationDiverged as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    summary = write_results(out, res, plots=not args.no_plots)
    if not args.no_animation and importlib.util.find_spec("mtb_mbs.report.animation") is not None:
        try:
            from mtb_mbs.report.animation import export_animation

            t0, t1 = animation_window(res.rows, summary)
            export_animation(out, out / "animation.html", t0, t1)
        except (ImportError, ValueError) as exc:
            print(f"note: animation not exported ({exc})", file=sys.stderr)
    f = summary["dominant_frequency_hz"]
    print(f"{sc.name}: {summary['duration_s']:.3g} s simulated in {res.wall_solve_s:.3g} s "
          f"(real-time factor {summary['real_time_factor']:.3g}); dominant vibration frequency "
          f"{f:.3g} Hz (pad force {summary['brake_force_dominant_frequency_hz']:.3g} Hz); vibrations grow: {summary['vibrations_grow']}; results in {out}")
    print(f"{sc.name}: {summary['stability_verdict']}")
    return 0


def animation_window(rows, summary, length_s: float = 1.0) -> tuple[float, float]:
    """1 s around the largest brake-force oscillation inside the analysis window (else the last second)."""
    import numpy as np
    from mtb_mbs.report.results import envelope

    t = rows["t"]
    w0, w1 = summary.get("analysis_window_s", [float(t[0]), float(t[-1])])
    sel = (t >= w0) & (t <= w1)
    tc = float(t[-1]) - 0.5 * length_s
    if sel.sum() > 10:
        _, env = envelope(t[sel], rows["F_brake"][sel], 0.2)
        if env.max() > 0:
            tc = float(t[sel][int(np.argmax(env))])
    t0 = max(float(t[0]), min(tc - 0.5 * length_s, float(t[-1]) - length_s))
    return t0, min(float(t[-1]), t0 + length_s)


def main(argv=None) -> int:  # standalone use: python -m mtb_mbs.cli.run ...
    ap = argparse.ArgumentParser(prog="mtb-mbs")
    sub = ap.add_subparsers(dest="command", required=True)
    register(sub)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
