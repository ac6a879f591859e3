"""The ``inpipe`` console command."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_build(args) -> int:
    from .build import build_all

    try:
        paths = build_all(args.out, names=args.only)
    except (ValueError, RuntimeError) as e:  # an unknown name, no compiler for an FMU asked for, a failed compile
        print(f"inpipe build: {e}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


#: modules of inpipe that add subcommands with a function register(subparsers)
EXTRA_COMMAND_MODULES = ("ssp", "regress", "sweep")


def add_plant_impl(p) -> None:
    """The ``--plant-impl`` option of the commands that build a plant FMU."""
    from .build import PLANT_IMPLS

    p.add_argument("--plant-impl", choices=PLANT_IMPLS, default="native",
                   help="plant to build when --plant is not given: the native FMI 2.0 FMU "
                        "(InPipePlant_native_fmi2.fmu, no Python inside; the pythonfmu plant where no C "
                        "compiler is found) or the pythonfmu InPipePlant.fmu [default: native]")


def _fmus(args):
    """The plant and controller FMUs: the ones given, else freshly built into --build."""
    from .build import build_fmu, build_plant

    plant = args.plant or build_plant(args.build, getattr(args, "plant_impl", "native"))
    controller = args.controller or build_fmu("InPipeController", args.build)
    if args.plant or args.controller:
        from . import scenarios

        scenarios.THIRD_PARTY["ignore_unknown_start"] = True
        print("inpipe: a third-party FMU is used: start values it does not have are skipped", file=sys.stderr)
    return plant, controller


def _cmd_simulate(args) -> int:
    from .scenarios import run_scenario, scenarios

    S = scenarios(args.t_scale)
    if args.name not in S:
        print(f"inpipe simulate: unknown scenario {args.name!r}; expected one of {', '.join(S)}", file=sys.stderr)
        return 2
    plant, controller = _fmus(args)
    s = run_scenario(S[args.name], plant, controller, args.out, progress=not args.quiet)
    unexpected = []
    for label, info in s["runs"].items():
        if info["ok"]:
            status = "ok"
        elif info["may_fail"]:
            status = f"failed (a finding of this scenario): {info['message']}"
        else:
            status = f"FAILED: {info['message']}"
            unexpected.append(label)
        print(f"{args.name}: {label}: {info['rows']} rows, {info['wall_time_s']:.1f} s: {status}")
    print(f"results in {Path(args.out) / args.name}")
    failed = [k for k, v in s["runs"].items() if not v["ok"]]
    if unexpected or (failed and args.strict):
        print(f"inpipe simulate: {len(unexpected or failed)} run(s) failed", file=sys.stderr)
        return 1
    return 0


def _parse_sets(items):
    """``--set plant.mu=0.3 --set controller.law=lqr`` -> ({"mu": 0.3}, {"law": "lqr"})."""
    out = {"plant": {}, "controller": {}}
    for item in items or []:
        key, sep, value = item.partition("=")
        fmu, dot, name = key.partition(".")
        if not sep or not dot or fmu not in out or not name:
            raise SystemExit(f"inpipe run: --set {item!r}: expected plant.NAME=VALUE or controller.NAME=VALUE")
        v = value
        for conv in (int, float):
            try:
                v = conv(value)
                break
            except ValueError:
                continue
        if value.lower() in ("true", "false"):
            v = value.lower() == "true"
        out[fmu][name] = v
    return out["plant"], out["controller"]


def _cmd_run(args) -> int:
    from .master import cosimulate

    plant_start, controller_start = _parse_sets(args.set)
    plant, controller = _fmus(args)
    res = cosimulate(plant, controller, args.t_end, args.step, plant_start=plant_start,
                     controller_start=controller_start, tolerance=args.tolerance, coupling=args.coupling,
                     csv_path=args.out, progress=not args.quiet)
    print(f"{res.data.shape[0]} rows written to {args.out} ({res.wall_time:.1f} s)")
    if not res.ok:
        print(f"inpipe run: co-simulation failed: {res.message}", file=sys.stderr)
        return 1
    return 0


def _grid(text):
    """``"9x9"`` or ``"9,9"`` -> (9, 9): phi_0 points by alpha_0 points."""
    parts = text.lower().replace(",", "x").split("x")
    try:
        n = tuple(int(p) for p in parts)
    except ValueError:
        n = ()
    if len(n) != 2 or min(n) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected N_PHIxN_ALPHA with integers >= 1, e.g. 9x9")
    return n


def _cmd_report(args) -> int:
    from .report import check_options, make_report

    try:  # before the FMUs are built
        check_options(args.only, args.domain_grid, args.samples, args.workers, args.t_scale)
    except ValueError as e:
        print(f"inpipe report: {e}", file=sys.stderr)
        return 2
    plant, controller = _fmus(args)
    try:
        path = make_report(plant, controller, args.out, t_scale=args.t_scale, names=args.only,
                           progress=not args.quiet, domain_grid=args.domain_grid, robustness_samples=args.samples,
                           workers=args.workers, scheduler=args.scheduler, dask=args.dask)
    except (ValueError, RuntimeError) as e:
        print(f"inpipe report: {e}", file=sys.stderr)
        return 2
    print(path)
    return 0


def _common(p, out="report"):
    p.add_argument("--out", type=Path, default=Path(out), help=f"output directory [default: {out}/]")
    p.add_argument("--plant", type=Path, default=None, help="plant FMU to use instead of building one (--plant-impl)")
    p.add_argument("--controller", type=Path, default=None,
                   help="controller FMU to use instead of building InPipeController.fmu")
    p.add_argument("--build", type=Path, default=Path("build"), help="where FMUs are built [default: build/]")
    add_plant_impl(p)
    p.add_argument("--t-scale", type=float, default=1.0, help="scale every horizon (e.g. 0.1 for a quick look)")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="inpipe", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build InPipePlant.fmu, InPipeController.fmu, InPipeSystem.ssp and the native "
                                     "plants InPipePlant_native_fmi2.fmu, InPipePlant_native_fmi3.fmu")
    b.add_argument("--out", type=Path, default=Path("build"), help="output directory [default: build/]")
    b.add_argument("--only", nargs="*", default=None,
                   help="build only these FMUs (InPipePlant, InPipeController, InPipePlant_native_fmi2, "
                        "InPipePlant_native_fmi3)")
    b.set_defaults(func=_cmd_build)
    s = sub.add_parser("simulate", help="run one scenario (obstacle, ramp, disturbance, domain)")
    s.add_argument("name")
    _common(s, out="out")
    s.add_argument("--strict", action="store_true", help="exit 1 if any run of the scenario failed")
    s.set_defaults(func=_cmd_simulate)
    c = sub.add_parser("run", help="one co-simulation of a plant and a controller FMU, results as CSV")
    c.add_argument("--t-end", type=float, default=10.0, help="stop time [s] (start 0)")
    c.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    c.add_argument("--tolerance", type=float, default=1e-8, help="relative tolerance for both FMUs")
    c.add_argument("--coupling", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    c.add_argument("--set", action="append", metavar="FMU.NAME=VALUE",
                   help="start value, e.g. plant.equations=lagrange or controller.law=pole_placement")
    c.add_argument("--plant", type=Path, default=None, help="plant FMU [default: build one, see --plant-impl]")
    c.add_argument("--controller", type=Path, default=None,
                   help="controller FMU [default: build InPipeController.fmu]")
    c.add_argument("--build", type=Path, default=Path("build"), help="where FMUs are built [default: build/]")
    add_plant_impl(c)
    c.add_argument("--out", type=Path, default=Path("run.csv"), help="CSV file [default: run.csv]")
    c.add_argument("--quiet", action="store_true")
    c.set_defaults(func=_cmd_run)
    r = sub.add_parser("report", help="build the FMUs, run every scenario, write report.md with figures")
    _common(r)
    from .report import DOMAIN_GRID, ROBUSTNESS_SAMPLES, SECTIONS

    r.add_argument("--only", nargs="*", default=None, choices=SECTIONS, metavar="SECTION",
                   help=f"only these sections ({', '.join(SECTIONS)})")
    r.add_argument("--domain-grid", type=_grid, default=DOMAIN_GRID, metavar="NPHIxNALPHA",
                   help="basin grid: phi_0 over [-2, 2] rad by alpha_0 - alpha_op over [-10, 10] deg "
                        f"[default: {DOMAIN_GRID[0]}x{DOMAIN_GRID[1]}]")
    r.add_argument("--samples", type=int, default=ROBUSTNESS_SAMPLES,
                   help=f"plant samples of the robustness sweep per law and variant [default: {ROBUSTNESS_SAMPLES}]")
    r.add_argument("--workers", type=int, default=None,
                   help="sweep workers (1: serial) or LocalCluster size [default: the machine's cores]")
    r.add_argument("--scheduler", default=None, help="run the sweeps on this Dask scheduler (tcp://host:8786)")
    r.add_argument("--dask", action="store_true", help="run the sweeps on a Dask LocalCluster started here")
    r.set_defaults(func=_cmd_report)
    # further commands live in their own modules; each has register(subparsers)
    import importlib

    for name in EXTRA_COMMAND_MODULES:
        try:
            mod = importlib.import_module(f"inpipe.{name}")
        except ImportError:
            continue
        mod.register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
