"""The generic part of `ambex sweep`: the arguments of a design and of its runs, and running it.

The application adds its own feature options and passes a features object to `run` (ambex.cli does).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..engine.fmi import ComponentError
from .api import SweepError, run_sweep
from .design import DESIGNS, Design, DesignError, parse_vary, read_case_file


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..engine.algorithms import ALGORITHMS

    p.add_argument("system", help="an .ssp archive, an .ssd file next to its FMUs, or 'default'")
    p.add_argument("--vary", action="append", default=[], metavar="COMP.VAR=SPEC",
                   help="a parameter and its values: a list 0,0.5,1; a range START:STOP:COUNT; for --design "
                        "lhs/random also START:STOP, uniform(a,b), loguniform(a,b), normal(mean,std) (repeatable)")
    p.add_argument("--design", default="grid", choices=DESIGNS,
                   help="grid: every combination (default); lhs: Latin hypercube; random: independent draws")
    p.add_argument("--samples", type=int, metavar="N", help="number of cases of an lhs or random design")
    p.add_argument("--seed", type=int, default=0, help="seed of an lhs or random design (default 0)")
    p.add_argument("--cases", type=Path, metavar="FILE.csv",
                   help="the cases as a CSV file: a header of COMP.VAR names, one case per row (instead of --vary)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="a parameter with the same value in every case (repeatable); VAR=VALUE without COMP "
                        "sets it on every component that has a parameter VAR, as `ambex run --set` does")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="the sweep folder (sweep.json, cases/*.parquet, series/); rerun to continue it")
    p.add_argument("--stop-time", type=float, metavar="T", help="stop time [s] (default: the system's)")
    p.add_argument("--start-time", type=float, metavar="T0", help="start time [s]")
    p.add_argument("--step", type=float, metavar="H", help="communication step size [s]")
    p.add_argument("--algorithm", default="jacobi", choices=sorted(ALGORITHMS), help="master algorithm")
    p.add_argument("--series", action="append", default=[], metavar="COMP.VAR",
                   help="also keep this recorded signal of every case as a float64 time series (repeatable)")
    p.add_argument("--series-every", type=int, default=1, metavar="N",
                   help="keep every N-th sample of the series (default 1: all)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="use a running Dask scheduler (default: a local cluster of one worker process per core)")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes of the local cluster (default: cores)")
    p.add_argument("--retry-failed", action="store_true", help="run the cases that failed before again")
    p.add_argument("--dry-run", action="store_true",
                   help="check everything and list the cases that would run; run and write nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def design_from_args(args):
    if args.cases is not None:
        if args.vary:
            raise DesignError("give either --vary or --cases, not both")
        return read_case_file(args.cases)
    return Design(tuple(parse_vary(args.vary)), kind=args.design, samples=args.samples,
                  seed=args.seed if args.design != "grid" else None)


def fixed_from_args(items: list[str]) -> dict:
    fixed = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise DesignError(f"--set {item!r}: expected COMP.VAR=VALUE or VAR=VALUE")
        fixed[name.strip()] = value.strip()
    return fixed


def run(args, system_path: Path, features=None) -> int:
    """Run the sweep the arguments describe; one line and exit status 2 for anything that stops it early."""
    prog = "ambex sweep"
    try:
        if args.workers is not None and args.workers < 1:
            raise DesignError(f"--workers {args.workers}: need at least 1")
        summary = run_sweep(system_path, design_from_args(args), args.out, scheduler=args.scheduler,
                            workers=args.workers, retry_failed=args.retry_failed, progress=not args.quiet,
                            stop_time=args.stop_time, step_size=args.step, start_time=args.start_time,
                            algorithm=args.algorithm, features=features, series=args.series or None,
                            series_every=args.series_every, fixed=fixed_from_args(args.set), dry_run=args.dry_run)
    except (SweepError, DesignError, ComponentError) as exc:  # ComponentError: an FMU that cannot be read
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{prog}: cannot write the sweep folder {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; the finished cases are in {args.out / 'cases'}: run the same command again "
              "to do the rest", file=sys.stderr)
        return 130
    if args.dry_run:
        print(f"{summary.total} cases: {summary.skipped} already done, {len(summary.todo)} would run")
        for case in summary.todo[:10]:
            print("  " + ", ".join(f"{k}={v!r}" for k, v in case.items()))
        if len(summary.todo) > 10:
            print(f"  ... and {len(summary.todo) - 10} more")
        return 0
    if not args.quiet:
        print(f"{summary.total} cases: {summary.skipped} already done, {summary.ran} run now "
              f"({summary.ok} ok, {summary.failed} failed) in {summary.wall_time_s:.1f} s; results: "
              f"{args.out / 'cases'}")
        for line in summary.failures:
            print(f"  failed {line}")
    return 0
