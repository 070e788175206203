"""The `ambex` command: build the FMUs, run a system, reproduce the paper, diagnose a vibration record."""
from __future__ import annotations

import argparse
import signal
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
  ambex sweep default --vary BiasCurrent.i_bias=0:2:5 --vary BearingPedestal.shaft_speed=600,1800 --out out/sw
  ambex study amb-gain --out out/amb-gain     where the AMB helps and where it misleads (heat maps)
"""


def main(argv: list[str] | None = None) -> int:
    """Run the `ambex` command; exit status 0, 1 (a run stopped by an FMU error), 2 (bad arguments or files),
    130 (Ctrl-C, SIGINT) or 143 (SIGTERM): 128 + the signal's number, as a shell reports a signal."""
    try:
        previous = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread
        previous = None
    try:
        return _main(argv)
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"ambex: interrupted ({signal.Signals(signum).name}); results written so far are kept "
              "(marked incomplete)", file=sys.stderr)
        return 128 + signum
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _terminate(signum, frame):
    # SIGTERM stops the command as Ctrl-C does (a run in progress finishes its files cleanly).
    from .engine.run import Interrupted
    raise Interrupted(signum)


def _main(argv: list[str] | None) -> int:
    parser = argparse.ArgumentParser(
        prog="ambex", formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
        description="Co-simulation of a ball bearing with an inner-race fault made visible by an active magnetic "
                    "bearing (Xu, Zhou, Jin): FMI 2.0 FMUs and the master that steps them.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    # Only the chosen command's module is imported (paper and diagnose load scipy, over a second): a command
    # starts sooner, and Ctrl-C or a kill meets less start-up.
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = next((a for a in argv if not a.startswith("-")), None)

    def command(name, module, handler=None, add=None, **kw):
        p = sub.add_parser(name, **kw)
        if name == chosen:
            if module is not None:
                import importlib
                mod = importlib.import_module(f".bearing.{module}", __package__)
                add, handler = mod.add_arguments, mod.run
            add(p)
            p.set_defaults(handler=handler)

    command("build", "build", help="build the FMUs and the SSP systems (same as python build_fmu.py)",
            description="Build BearingPedestal.fmu, AmbActuator.fmu, BiasCurrent.fmu (and the other FMUs) "
                        "and the SSP systems from fmu_src/.")
    command("run", None, run_command, add_run_arguments,
            help="co-simulate a system (.ssp or .ssd) and write CSV + JSON results",
            formatter_class=argparse.RawDescriptionHelpFormatter,
            description="Co-simulate a system with a fixed-step master. Times default to the system's "
                        "DefaultExperiment (the shipped system: 0 to 1.2 s, H = 5e-5 s). Exit status: 0 done, 1 "
                        "stopped by an FMU error, 2 bad arguments or files, 130 Ctrl-C, 143 SIGTERM.")
    command("paper", "paper", help="reproduce the paper's Fig. 5: with and without AMB force (the main job)",
            description="Run the default system at 1800 rpm, l = 0.2 mm, 1.2 s with bias current 1 A and "
                        "0 A; write the figures, summary.json and the CSV results.")
    command("diagnose", "diagnose_cmd",
            help="bearing fault classification of results CSVs or .mat records (files or folders; a confusion "
                 "table for labelled ones)",
            description="Shaft speed from the signal, squared envelope spectrum (impulsive records pre-whitened, "
                        "the others in the kurtogram's band), fault-frequency families and a classification "
                        "(inner race, outer race, ball, none) of each record; for several records, a confusion "
                        "table against their labels.")

    p = sub.add_parser("sweep", help="a parameter study on Dask: cases of a design, bearing features per case",
                       description="Run a system for every case of a design (grid, Latin hypercube, random, or a "
                                   "CSV of cases) on a Dask cluster, with the features of ambex.diagnosis per case, "
                                   "into a Parquet dataset. Rerun the same command to continue a killed sweep.")
    from .sweep import cli as sweep_cli
    from .bearing import study
    sweep_cli.add_arguments(p)
    study.add_feature_arguments(p)
    p.set_defaults(handler=study.sweep_command)

    p = sub.add_parser("study", help="shipped studies: amb-gain (where the AMB makes a fault visible)",
                       description="amb-gain: inner-race indicator and BPFI amplitude over bias current x shaft "
                                   "speed x dent length, with sensor noise; heat maps of the gain against 0 A.")
    study.add_study_arguments(p)
    p.set_defaults(handler=study.study_command)

    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    return int(args.handler(args) or 0)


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
    p.add_argument("--name", default="results", help="file name stem of the results, inside --out (default: results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument("--build", choices=("python", "native"), default=None,
                   help="FMUs of the shipped system ('default' only): python (pythonfmu, the default) or native (C)")


def run_command(args) -> int:
    from . import load_system
    from .engine.fmi import ComponentError
    from .engine.interface import IncompatibleComponent
    from .engine.observers import FolderInUse
    from .engine.run import SimulationError

    try:
        from .engine.run import check_run_name
        check_run_name(args.name)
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
                      run_name=args.name, progress=not args.quiet, keep_rows=False)
    except SimulationError as exc:
        print(f"ambex run: stopped: {exc}", file=sys.stderr)
        m = exc.results.metadata
        if m.get("earlier_results_kept"):
            print(f"ambex run: no row was computed; the earlier results in {m['earlier_results_kept']} are kept",
                  file=sys.stderr)
        else:
            print(f"ambex run: the {m.get('rows', 0)} rows computed so far are in "
                  f"{args.out / (args.name + '.csv')}, and {args.name}.json says completed: false", file=sys.stderr)
        return 1
    except (ValueError, KeyError, ComponentError) as exc:
        print(f"ambex run: {_text(exc)}", file=sys.stderr)
        return 2
    except FolderInUse as exc:
        print(f"ambex run: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. --out not writable
        print(f"ambex run: cannot write the results: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        m = res.metadata
        print(f"{m['system']}: {m['algorithm']}, H = {m['step_size']:g} s, {m['start_time']:g} to {m['stop_time']:g} s, "
              f"{m['rows']} rows, wall {m['wall_time_s']:.2f} s (real-time factor {m['real_time_factor']:.2f})")
        print(f"results: {args.out / (args.name + '.csv')} (+ .json)")
    return 0


def _text(exc: BaseException) -> str:
    return exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)


if __name__ == "__main__":
    sys.exit(main())
