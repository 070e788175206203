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
  ambex run default --build native             the same with the native (C) FMUs of build/fmus/native
  ambex run build/fmus/ambex.ssp --set BiasCurrent.i_bias=0.5 --record BearingPedestal.a_y_p
  ambex run default --replace BiasCurrent=my_controller.fmu --algorithm gauss-seidel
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

    p = sub.add_parser("paper", help="reproduce the paper's Fig. 5: with and without AMB force (the main job)",
                       description="Run the default system at 1800 rpm, l = 0.2 mm, 1.2 s with bias current 1 A and "
                                   "0 A; write the figures, summary.json and the CSV results.")
    from .bearing import paper
    paper.add_arguments(p)
    p.set_defaults(handler=paper.run)

    p = sub.add_parser("diagnose", help="bearing fault classification of results CSVs or .mat records (files or "
                                        "folders; a confusion table for labelled ones)",
                       description="Shaft speed from the signal, squared envelope spectrum (impulsive records "
                                   "pre-whitened, the others in the kurtogram's band), "
                                   "fault-frequency families and a classification (inner race, outer race, ball, "
                                   "none) of each record; for several records, a confusion table against their "
                                   "labels.")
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


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    from .engine.algorithms import ALGORITHMS
    p.add_argument("system", help="an .ssp archive, an .ssd file next to its FMUs, or 'default'")
    p.add_argument("--stop-time", type=float, metavar="T", help="stop time [s]")
    p.add_argument("--start-time", type=float, metavar="T0", help="start time [s]")
    p.add_argument("--step", type=float, metavar="H", help="communication step size [s]")
    p.add_argument("--algorithm", default="jacobi", choices=sorted(ALGORITHMS), help="master algorithm (default: jacobi)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="set a parameter, e.g. BiasCurrent.i_bias=0 (repeatable)")
    p.add_argument("--replace", action="append", default=[], metavar="COMP=PATH.fmu",
                   help="use another FMU for a component, checked against its connections first (repeatable)")
    p.add_argument("--record", action="append", default=None, metavar="COMP.VAR",
                   help="record only these variables (repeatable; COMP.* for all outputs of COMP; default: all outputs)")
    p.add_argument("--decimation", type=int, default=1, metavar="N", help="record every N-th step (default 1)")
    p.add_argument("--out", type=Path, default=Path("ambex-run"), metavar="DIR",
                   help="folder for results.csv and results.json (default: ./ambex-run)")
    p.add_argument("--name", default="results", help="file name stem of the results (default: results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument("--build", choices=("python", "native"), default=None,
                   help="FMUs of the shipped system ('default' only): python (pythonfmu, the default) or native (C)")


def run_command(args) -> int:
    from . import load_system
    from .engine.fmi import ComponentError
    from .engine.interface import IncompatibleComponent
    from .engine.run import SimulationError

    try:
        sim = load_system(args.system, build=args.build)
        for item in args.replace:
            comp, sep, path = item.partition("=")
            if not sep:
                raise ValueError(f"--replace {item!r}: expected COMP=PATH.fmu")
            dropped = sim.replace(comp, path)
            if dropped and not args.quiet:
                print(f"ambex run: {comp}: {Path(path).name} has no {', '.join(dropped)}; "
                      "the system's values for them are not used", file=sys.stderr)
        for item in args.set:
            name, sep, value = item.partition("=")
            if not sep:
                raise ValueError(f"--set {item!r}: expected COMP.VAR=VALUE")
            sim.set(name.strip(), value.strip())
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


def _text(exc: BaseException) -> str:
    return exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)


if __name__ == "__main__":
    sys.exit(main())
