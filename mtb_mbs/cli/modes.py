"""`mtb-mbs modes [--scenario FILE] [--json]`: in-plane frame modes with the magnets attracted."""
from __future__ import annotations

import argparse
import json

from mtb_mbs.cli.params import _load


def register(subparsers) -> argparse.ArgumentParser:
    """Add the `modes` subcommand to an argparse subparsers object."""
    from mtb_mbs.cli.common import add_scenario_option

    m = subparsers.add_parser("modes", help="in-plane frame modes with the magnets attracted")
    add_scenario_option(m)
    m.add_argument("--json", action="store_true", help="print the modes as JSON")
    m.set_defaults(func=cmd_modes)
    return m


def cmd_modes(args) -> int:
    from mtb_mbs.model.derived import attracted_modes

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
