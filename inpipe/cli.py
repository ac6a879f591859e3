"""The ``inpipe`` console command."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_build(args) -> int:
    from .build import build_all

    for p in build_all(args.out, names=args.only):
        print(p)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="inpipe", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build InPipePlant.fmu and InPipeController.fmu")
    b.add_argument("--out", type=Path, default=Path("build"), help="output directory [default: build/]")
    b.add_argument("--only", nargs="*", default=None, help="build only these FMUs (InPipePlant, InPipeController)")
    b.set_defaults(func=_cmd_build)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
