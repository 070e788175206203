"""The `ambex` command: build the FMUs, run a system, reproduce the paper, diagnose a vibration record."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

EPILOG = """\
examples:
  ambex paper                                  reproduce Fig. 5 of the paper into out/paper
  ambex build                                  build the FMUs and ambex.ssp into build/fmus
  ambex run default --stop-time 0.2            run the shipped system (BearingPedestal + AmbActuator + BiasCurrent)
  ambex run build/fmus/ambex.ssp --set BiasCurrent.i_bias=0.5 --record BearingPedestal.a_y_p
  ambex run default --replace BiasCurrent=my_controller.fmu --algorithm gauss-seidel
  ambex run default --replace BiasCurrent=ctrl.fmu --map i1=coil_top --map i2=coil_bot --map dx=x_meas --save-ssp my.ssp
  ambex connect default --replace BiasCurrent=build/fmus/PdController.fmu --set BiasCurrent.kp=2e5 -o pd.ssp
  ambex diagnose out/results.csv --signal BearingPedestal.a_y_p --rpm 1800
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="ambex", formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
        description="Co-simulation of a ball bearing with an inner-race fault made visible by an active magnetic "
                    "bearing (Xu, Zhou, Jin): FMI 2.0 FMUs and the master that steps them.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    from .bearing import build
    p = sub.add_parser("build", help="build the FMUs and the SSP systems (same as python build_fmu.py)",
                       description="Build BearingPedestal.fmu, AmbActuator.fmu, BiasCurrent.fmu (and the other FMUs) "
                                   "and the SSP systems from fmu_src/.")
    build.add_arguments(p)
    p.set_defaults(handler=build.run)

    p = sub.add_parser("run", help="co-simulate a system (.ssp or .ssd) and write CSV + JSON results",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Co-simulate a system with a fixed-step master. Times default to the system's "
                                   "DefaultExperiment (the shipped system: 0 to 1.2 s, H = 5e-5 s).")
    add_run_arguments(p)
    p.set_defaults(handler=run_command)

    p = sub.add_parser("connect", help="swap components, map names, set values and write the result as an .ssp",
                       description="Write a system changed by --replace/--map/--set as an SSP 1.0 archive (the FMUs "
                                   "inside), checked as ambex run checks it, without running it.")
    add_edit_arguments(p)
    p.add_argument("--out", "-o", type=Path, required=True, metavar="PATH.ssp", help="the SSP archive to write")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(handler=connect_command)

    p = sub.add_parser("paper", help="reproduce the paper's Fig. 5: with and without AMB force (the main job)",
                       description="Run the default system at 1800 rpm, l = 0.2 mm, 1.2 s with bias current 1 A and "
                                   "0 A; write the figures, summary.json and the CSV results.")
    from .bearing import paper
    paper.add_arguments(p)
    p.set_defaults(handler=paper.run)

    p = sub.add_parser("diagnose", help="envelope analysis and fault classification of a results CSV or .mat record",
                       description="Envelope spectrum, fault-frequency families and a classification (inner race, "
                                   "outer race, ball, none) of one vibration signal.")
    from .bearing import diagnose_cmd
    diagnose_cmd.add_arguments(p)
    p.set_defaults(handler=diagnose_cmd.run)

    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("ambex: interrupted; results written so far are kept (marked incomplete)", file=sys.stderr)
        return 130


def add_edit_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("system", help="an .ssp archive, an .ssd file next to its FMUs, or 'default'")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="set a parameter, e.g. BiasCurrent.i_bias=0 (repeatable)")
    p.add_argument("--replace", action="append", default=[], metavar="COMP=PATH.fmu",
                   help="use another FMU for a component, checked against its connections first (repeatable)")
    p.add_argument("--map", action="append", default=[], metavar="NAME=NEW_NAME",
                   help="with --replace: what the system calls NAME is the new FMU's NEW_NAME, e.g. i1=coil_top or "
                        "dx=x_meas (repeatable; COMP.NAME=NEW_NAME when several components are replaced)")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    from .engine.algorithms import ALGORITHMS
    add_edit_arguments(p)
    p.add_argument("--stop-time", type=float, metavar="T", help="stop time [s]")
    p.add_argument("--start-time", type=float, metavar="T0", help="start time [s]")
    p.add_argument("--step", type=float, metavar="H", help="communication step size [s]")
    p.add_argument("--algorithm", default="jacobi", choices=sorted(ALGORITHMS), help="master algorithm (default: jacobi)")
    p.add_argument("--save-ssp", type=Path, metavar="PATH.ssp",
                   help="also write the system as changed by --replace/--map/--set as an SSP archive, before the run")
    p.add_argument("--record", action="append", default=None, metavar="COMP.VAR",
                   help="record only these variables (repeatable; COMP.* for all outputs of COMP; default: all outputs)")
    p.add_argument("--decimation", type=int, default=1, metavar="N", help="record every N-th step (default 1)")
    p.add_argument("--out", type=Path, default=Path("ambex-run"), metavar="DIR",
                   help="folder for results.csv and results.json (default: ./ambex-run)")
    p.add_argument("--name", default="results", help="file name stem of the results (default: results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def _edited(args, prog: str):
    """The system of `args` with its --replace/--map/--set applied and checked (open inputs refused)."""
    from . import load_system

    sim = load_system(args.system)
    replacements = [_pair(item, "--replace", "COMP=PATH.fmu") for item in args.replace]
    mappings = _mappings(args.map, [comp for comp, _ in replacements])
    for comp, path in replacements:
        dropped = sim.replace(comp, path, mappings.get(comp))
        if not args.quiet:
            if dropped:
                print(f"{prog}: {comp}: {Path(path).name} has no {', '.join(dropped)}; "
                      "the system's values for them are not used", file=sys.stderr)
            for note in sim.notes:
                print(f"{prog}: {note}", file=sys.stderr)
    for item in args.set:
        name, value = _pair(item, "--set", "COMP.VAR=VALUE")
        sim.set(name, value)
    sim.check()
    return sim


def _save_ssp(sim, path: Path, prog: str, quiet: bool) -> Path:
    import warnings

    with warnings.catch_warnings(record=True) as caught:  # one line each, as the rest of the CLI's notes
        warnings.simplefilter("always")
        path = sim.save_ssp(path)
    if not quiet:
        for w in caught:
            print(f"{prog}: note: {w.message}", file=sys.stderr)
        print(f"system: {path}")
    return path


def connect_command(args) -> int:
    from .engine.fmi import ComponentError

    try:
        _save_ssp(_edited(args, "ambex connect"), args.out, "ambex connect", args.quiet)
    except (ValueError, KeyError, ComponentError, OSError) as exc:
        print(f"ambex connect: {_text(exc)}", file=sys.stderr)
        return 2
    return 0


def run_command(args) -> int:
    from .engine.fmi import ComponentError
    from .engine.interface import IncompatibleComponent
    from .engine.run import SimulationError

    try:
        sim = _edited(args, "ambex run")
        if args.save_ssp is not None:
            _save_ssp(sim, args.save_ssp, "ambex run", args.quiet)
    except (ValueError, KeyError, IncompatibleComponent, ComponentError, OSError) as exc:
        print(f"ambex run: {_text(exc)}", file=sys.stderr)
        return 2
    try:
        res = sim.run(stop_time=args.stop_time, step_size=args.step, start_time=args.start_time,
                      algorithm=args.algorithm, record=args.record, decimation=args.decimation, out_dir=args.out,
                      run_name=args.name, progress=not args.quiet)
    except SimulationError as exc:
        print(f"ambex run: stopped: {exc}", file=sys.stderr)
        print(f"ambex run: the {len(exc.results.data)} rows computed so far are in {args.out / (args.name + '.csv')}, "
              f"and {args.name}.json says completed: false", file=sys.stderr)
        return 1
    except (ValueError, KeyError, ComponentError) as exc:
        print(f"ambex run: {_text(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. --out not writable
        print(f"ambex run: cannot write the results: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        m = res.metadata
        print(f"{m['system']}: {m['algorithm']}, H = {m['step_size']:g} s, {m['start_time']:g} to {m['stop_time']:g} s, "
              f"{len(res.data)} rows, wall {m['wall_time_s']:.2f} s (real-time factor {m['real_time_factor']:.2f})")
        print(f"results: {args.out / (args.name + '.csv')} (+ .json)")
    return 0


def _pair(item: str, option: str, form: str) -> tuple[str, str]:
    left, sep, right = item.partition("=")
    if not sep or not left.strip() or not right.strip():
        raise ValueError(f"{option} {item!r}: expected {form}")
    return left.strip(), right.strip()


def _mappings(items: list[str], replaced: list[str]) -> dict[str, dict[str, str]]:
    """--map NAME=NEW or COMP.NAME=NEW, grouped by replaced component."""
    out: dict[str, dict[str, str]] = {}
    for item in items:
        old, new = _pair(item, "--map", "NAME=NEW_NAME")
        comp, dot, name = old.partition(".")
        if not (dot and comp in replaced):  # a bare name (which may hold dots itself, as Modelica's do)
            if len(replaced) != 1:
                raise ValueError(f"--map {item!r}: say which replaced component it is for, COMP.{old}={new} "
                                 f"(replaced: {', '.join(replaced) or 'none, --map needs --replace'})")
            comp, name = replaced[0], old
        out.setdefault(comp, {})[name] = new
    return out


def _text(exc: BaseException) -> str:
    return exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)


if __name__ == "__main__":
    sys.exit(main())
