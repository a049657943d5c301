"""Command line interface `mtb-mbs`.

Builds the parser from one module per subcommand (mtb_mbs.cli.<name>: params,
modes, run, stability, animate, validate, study; each has ``register(subparsers)``)
and maps errors to exit codes.
"""
from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMAND_MODULES = ("params", "modes", "run", "stability", "animate", "validate", "study")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mtb-mbs", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(f"mtb_mbs.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"mtb_mbs.cli.{name}":
                continue
            raise
        mod.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from mtb_mbs.model.params import ParameterError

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
