"""`mtb-mbs scenarios [--json]`: the shipped scenarios and studies with their one-line descriptions."""
from __future__ import annotations

import json


def register(subparsers) -> None:
    """Add the `scenarios` subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        "scenarios", help="list the shipped scenarios and studies with one-line descriptions",
        description="List the scenarios (`mtb-mbs run NAME`, `--scenario NAME` of every command) and "
                    "studies (`mtb-mbs study NAME`) that ship with mtb-mbs. Every command also takes "
                    "the path of a TOML file instead of a name, e.g. a copy you edited.")
    p.add_argument("--json", action="store_true", help="print the list as JSON (name, path, description)")
    p.set_defaults(func=cmd_scenarios)


def cmd_scenarios(args) -> int:
    from mtb_mbs.model.resources import SCENARIO_DIR, STUDY_DIR, catalogue

    sc, st = catalogue("scenario"), catalogue("study")
    if args.json:
        print(json.dumps({"scenarios": sc, "studies": st}, indent=1))
        return 0
    w = max(len(e["name"]) for e in sc + st)
    print(f"scenarios (mtb-mbs run NAME, --scenario NAME; files in {SCENARIO_DIR}):")
    for e in sc:
        print(f"  {e['name']:<{w}}  {e['description']}")
    print(f"\nstudies (mtb-mbs study NAME; files in {STUDY_DIR}):")
    for e in st:
        print(f"  {e['name']:<{w}}  {e['description']}")
    return 0
