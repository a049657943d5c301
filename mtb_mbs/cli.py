"""Command line interface `mtb-mbs`.

Subcommands: params, modes (here); run, stability, animate, validate
(registered by their modules when present).
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys

import numpy as np

SUBCOMMAND_MODULES = ("cli_run", "cli_stability", "cli_animate", "cli_validate", "cli_study")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o))


def _load(args):
    from .model.params import load_params

    return load_params(args.scenario, section="params") if args.scenario else load_params()


def cmd_params(args) -> int:
    from .model.derived import derived
    from .model.params import params_to_dict

    p = _load(args)
    out = {"parameters": params_to_dict(p), "derived": derived(p)}
    if args.json:
        print(json.dumps(out, indent=2, default=_json_default))
        return 0
    d = out["derived"]

    def show(tab, indent=0):
        for k, v in tab.items():
            if isinstance(v, dict):
                print(" " * indent + f"[{k}]")
                show(v, indent + 2)
            else:
                print(" " * indent + f"{k} = {v}")

    print("# parameters (SI units; source: " + (args.scenario or "reference set") + ")")
    show(out["parameters"])
    print("\n# derived")
    print(f"attraction per magnet      {', '.join(f'{x:.1f}' for x in d['attraction_per_magnet_kN'])} kN")
    print(f"branch currents            i14 = {d['branch_currents_A']['i14']:.2f} A, i23 = {d['branch_currents_A']['i23']:.2f} A")
    print(f"current time constant      {d['current_time_constant_s']:.3f} s")
    print(f"inductance per magnet      {d['inductance_per_magnet_H']:.2f} H")
    print(f"static friction μ(0)       {d['static_friction_coefficient']:.3f}")
    print(f"flux drop at 100 km/h      {100 * d['flux_drop_100kmh']:.1f} % (elements front→rear: "
          + ", ".join(f"{100 * x:.0f}%" for x in d["element_flux_drop_100kmh"]) + ")")
    print(f"second asymmetric mode     {d['second_asymmetric_mode_hz']:.2f} Hz")
    print("frame modes                " + ", ".join(
        f"{f:.1f} Hz ({lab})" for f, lab in zip(d["frame_modes_hz"], d["frame_mode_labels"])))
    return 0


def cmd_modes(args) -> int:
    from .model.derived import attracted_modes

    modes = attracted_modes(_load(args))
    i2 = modes.second_asymmetric()
    rows = [{"index": i, "freq_hz": float(f), "label": lab, "description": desc,
             "second_asymmetric": i == i2}
            for i, (f, lab, desc) in enumerate(zip(modes.freq_hz, modes.labels, modes.description))]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("In-plane frame modes, magnets attracted (label: symmetry about longitudinal-lateral axes)")
    for r in rows:
        mark = "  <- second asymmetric (thesis 28 Hz mode)" if r["second_asymmetric"] else ""
        print(f"{r['index']:2d} {r['freq_hz']:8.2f} Hz  {r['description']}{mark}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mtb-mbs", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("params", help="print the resolved parameter set and derived quantities")
    p.add_argument("--scenario", metavar="FILE", help="scenario TOML whose [params] override the reference set")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_params)
    m = sub.add_parser("modes", help="in-plane frame modes with the magnets attracted")
    m.add_argument("--scenario", metavar="FILE")
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=cmd_modes)
    for name in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(f"mtb_mbs.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"mtb_mbs.{name}":
                continue
            raise
        mod.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from .model.params import ParameterError

    try:
        return int(args.func(args) or 0)
    except (ParameterError, FileNotFoundError) as exc:
        print(f"mtb-mbs: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        # our own error classes are ValueError subclasses with a readable message
        if type(exc).__module__.split(".")[0] in ("mtb_mbs", "geometry", "electromagnetics"):
            print(f"mtb-mbs: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
