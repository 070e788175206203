"""`ambex sweep` with the bearing features, and `ambex study amb-gain`: where the AMB pays off.

The paper shows one point (1800 rpm, l = 0.2 mm, 1 A). The amb-gain study runs the default system over
bias current x shaft speed x dent length (l = 0 is the healthy bearing), through the virtual accelerometer
(paper.SENSOR_NOISE_RMS), and draws heat maps of what the AMB changes against 0 A at the same speed and
dent: the inner-race fault indicator [dB] and the BPFI envelope amplitude [dB]; and, for the healthy
bearing, the indicator itself with the classification, i.e. where the AMB would make a healthy bearing
look faulty.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .features import BearingFeatures
from . import paper

#: The amb-gain grid (SPECs of ambex sweep): 0-2 A x 600-3000 rpm x four dent lengths, the paper's run.
AMB_GAIN = {
    "BiasCurrent.i_bias": "0:2:5",
    "BearingPedestal.shaft_speed": "600:3000:9",
    "BearingPedestal.dent_length": "0,0.0001,0.0002,0.0004",
}
AMB_GAIN_RUN = {"stop_time": 1.2, "step": 5e-5, "window_start": 0.6}


# ------------------------------------------------------------------------------------- ambex sweep
def add_feature_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("bearing features (ambex.diagnosis on one signal of each case)")
    g.add_argument("--signal", default=paper.SIGNAL, metavar="COMP.VAR",
                   help=f"the vibration signal analysed (default {paper.SIGNAL})")
    g.add_argument("--shaft-speed", default="BearingPedestal.shaft_speed", metavar="COMP.VAR",
                   help="the parameter giving the shaft speed in rpm (default BearingPedestal.shaft_speed)")
    g.add_argument("--window-start", type=float, metavar="T",
                   help="analyse from T to the stop time [s] (default: the second half of the run)")
    g.add_argument("--noise", type=float, default=0.0, metavar="RMS",
                   help="virtual accelerometer: add white noise of this RMS [m/s2] first (the paper command "
                        f"uses {paper.SENSOR_NOISE_RMS}; default 0: none)")
    g.add_argument("--noise-seed", type=int, default=paper.SENSOR_NOISE_SEED, help="seed of that noise")
    g.add_argument("--no-features", action="store_true", help="only run the cases (with --series: keep them)")


def _system(arg: str) -> Path:
    if arg == "default":
        from .build import default_ssp_path
        return default_ssp_path(build_if_missing=True)
    return Path(arg)


def _stop_time(system_path: Path, stop_time: float | None) -> float | None:
    if stop_time is not None:
        return stop_time
    from ..engine.ssp import read_system
    try:
        return read_system(system_path).experiment.stop_time
    except Exception:  # noqa: BLE001 - the sweep's own checks will say what is wrong with the system
        return None


def features_from_args(args, system_path: Path):
    if args.no_features:
        return None
    start = args.window_start
    if start is None:
        stop = _stop_time(system_path, args.stop_time)
        t0 = args.start_time or 0.0
        start = t0 + 0.5 * (stop - t0) if stop is not None else 0.0
    return BearingFeatures(signal=args.signal, shaft_speed=args.shaft_speed, window_start=start,
                           noise_rms=args.noise, noise_seed=args.noise_seed)


def sweep_command(args) -> int:
    from ..sweep import cli as sweep_cli

    system_path = _system(args.system)
    if not system_path.exists():
        print(f"ambex sweep: system not found: {system_path}", file=sys.stderr)
        return 2
    return sweep_cli.run(args, system_path, features_from_args(args, system_path))


# ------------------------------------------------------------------------------------- amb-gain
def add_study_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", choices=["amb-gain"], help="amb-gain: bias current x shaft speed x dent length")
    p.add_argument("--out", type=Path, default=Path("out/amb-gain"), metavar="DIR",
                   help="folder of the sweep and the figures (default out/amb-gain); rerun to continue")
    p.add_argument("--figures", type=Path, metavar="DIR", help="write the PNGs here instead of --out")
    for name, spec in AMB_GAIN.items():
        flag = {"BiasCurrent.i_bias": "--currents", "BearingPedestal.shaft_speed": "--speeds",
                "BearingPedestal.dent_length": "--dents"}[name]
        p.add_argument(flag, default=spec, metavar="SPEC", help=f"{name} (default {spec})"
                       + ("; must include 0" if flag == "--currents" else "; 0 gives the healthy-bearing map"
                          if flag == "--dents" else ""))
    p.add_argument("--stop-time", type=float, default=AMB_GAIN_RUN["stop_time"], metavar="T",
                   help=f"run length [s] (default {AMB_GAIN_RUN['stop_time']}); analysed over its second half")
    p.add_argument("--noise", type=float, default=paper.SENSOR_NOISE_RMS, metavar="RMS",
                   help=f"virtual accelerometer noise [m/s2] (default {paper.SENSOR_NOISE_RMS})")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use a running Dask scheduler")
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: cores)")
    p.add_argument("--quiet", action="store_true")


def study_command(args) -> int:
    from ..sweep import Design, DesignError, SweepError, parse_vary, read_results, run_sweep

    prog = "ambex study"
    system_path = _system("default")
    vary = {"BiasCurrent.i_bias": args.currents, "BearingPedestal.shaft_speed": args.speeds,
            "BearingPedestal.dent_length": args.dents}
    features = BearingFeatures(window_start=0.5 * args.stop_time, noise_rms=args.noise)
    try:
        design = Design(tuple(parse_vary([f"{k}={v}" for k, v in vary.items()])))
        for spec in design.specs:
            if spec.name == "BiasCurrent.i_bias" and not any(float(v) == 0.0 for v in spec.values):
                raise DesignError(f"--currents {spec.text}: the maps compare against 0 A, so 0 must be a value")
        summary = run_sweep(system_path, design, args.out / "sweep", scheduler=args.scheduler,
                            workers=args.workers, progress=not args.quiet, stop_time=args.stop_time,
                            step_size=AMB_GAIN_RUN["step"], features=features)
    except (SweepError, DesignError, ValueError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    df = read_results(args.out / "sweep")
    figures = args.figures or args.out
    files = amb_gain_figures(df, figures, threshold_db=_threshold(), noise_rms=args.noise)
    if not args.quiet:
        print(f"{summary.total} cases ({summary.skipped} from before, {summary.ok} ok and {summary.failed} failed "
              f"now) in {summary.wall_time_s:.0f} s")
        for f in files:
            print(f"figure: {f}")
    return 0


def _threshold() -> float:
    from ..diagnosis import DEFAULT_THRESHOLD_DB
    return DEFAULT_THRESHOLD_DB


def gain_table(df, value: str, *, ratio_db: bool = False):
    """Per (dent, current, speed): `value` minus its value at 0 A (same dent and speed); with `ratio_db`,
    20 log10 of the ratio instead. Returns {dent: (currents, speeds, matrix[current, speed])}."""
    ok = df[df["status"] == "ok"]
    out = {}
    for dent, g in ok.groupby("BearingPedestal.dent_length"):
        currents = np.sort(g["BiasCurrent.i_bias"].unique())
        speeds = np.sort(g["BearingPedestal.shaft_speed"].unique())
        m = np.full((currents.size, speeds.size), np.nan)
        base = g[g["BiasCurrent.i_bias"] == 0.0].set_index("BearingPedestal.shaft_speed")[value]
        for _, r in g.iterrows():
            i = int(np.searchsorted(currents, r["BiasCurrent.i_bias"]))
            j = int(np.searchsorted(speeds, r["BearingPedestal.shaft_speed"]))
            b = base.get(r["BearingPedestal.shaft_speed"], np.nan)
            v = r[value]
            if ratio_db:
                m[i, j] = 20 * math.log10(v / b) if v and b and v > 0 and b > 0 else np.nan
            else:
                m[i, j] = v - b if v is not None and b is not None else np.nan
        out[float(dent)] = (currents, speeds, m)
    return out


def value_table(df, dent: float, value: str):
    g = df[(df["status"] == "ok") & (df["BearingPedestal.dent_length"] == dent)]
    currents = np.sort(g["BiasCurrent.i_bias"].unique())
    speeds = np.sort(g["BearingPedestal.shaft_speed"].unique())
    m = np.full((currents.size, speeds.size), np.nan, dtype=object if value == "classification" else float)
    for _, r in g.iterrows():
        m[int(np.searchsorted(currents, r["BiasCurrent.i_bias"])),
          int(np.searchsorted(speeds, r["BearingPedestal.shaft_speed"]))] = r[value]
    return currents, speeds, m


def _heat(ax, currents, speeds, m, *, cmap, vmin, vmax, fmt="{:+.1f}", marks=None):
    im = ax.imshow(m, origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax,
                   extent=(-0.5, speeds.size - 0.5, -0.5, currents.size - 0.5))
    ax.set_xticks(range(speeds.size), [f"{s:g}" for s in speeds], fontsize=7)
    ax.set_yticks(range(currents.size), [f"{c:g}" for c in currents], fontsize=7)
    ax.set_xlabel("shaft speed [rpm]")
    ax.set_ylabel("bias current [A]")
    for i in range(currents.size):
        for j in range(speeds.size):
            v = m[i, j]
            text = "x" if not np.isfinite(v) else fmt.format(v)
            if marks is not None and marks[i, j]:
                text += f"\n{marks[i, j]}"
            ax.text(j, i, text, ha="center", va="center", fontsize=6)
    return im


def amb_gain_figures(df, out_dir: Path, threshold_db: float, noise_rms: float) -> list[Path]:
    """amb_gain_indicator.png, amb_gain_bpfi.png, amb_gain_healthy.png from the rows of the study."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    ind = gain_table(df, "indicator_inner_race_db")
    bpfi = gain_table(df, "env_bpfi_m_s2", ratio_db=True)
    faulty = [d for d in sorted(ind) if d > 0]
    for name, table, title, label in (
            ("amb_gain_indicator.png", ind, "inner-race fault indicator: gain against 0 A", "dB"),
            ("amb_gain_bpfi.png", bpfi, "BPFI envelope amplitude: gain against 0 A", "dB (20 log10 ratio)")):
        if not faulty:
            break
        fig = paper._canvas((max(6.0, 3.6 * len(faulty) + 1.2), 3.8))
        axes = fig.subplots(1, len(faulty), squeeze=False)[0]
        lim = max(3.0, float(np.nanmax(np.abs(np.concatenate([table[d][2].ravel() for d in faulty])))))
        for ax, d in zip(axes, faulty):
            im = _heat(ax, *table[d], cmap="RdBu_r", vmin=-lim, vmax=lim, marks=_class_marks(df, d))
            ax.set_title(f"dent l = {d * 1e3:g} mm", fontsize=9)
        fig.colorbar(im, ax=list(axes), label=label, shrink=0.9)
        fig.suptitle(f"{title}\nvirtual accelerometer noise {noise_rms:g} m/s2 RMS; IR: diagnose() finds the "
                     "inner-race fault", fontsize=9)
        fig.savefig(out_dir / name)
        files.append(out_dir / name)
    if 0.0 in ind:
        currents, speeds, level = value_table(df, 0.0, "indicator_inner_race_db")
        marks = _class_marks(df, 0.0)
        fig = paper._canvas((9.0, 3.6))
        a1, a2 = fig.subplots(1, 2)
        im = _heat(a1, currents, speeds, level.astype(float), cmap="viridis", vmin=0,
                   vmax=max(threshold_db * 1.5, float(np.nanmax(level.astype(float)))), fmt="{:.1f}", marks=marks)
        a1.set_title(f"healthy bearing: inner-race indicator [dB] (alarm >= {threshold_db:g} dB)", fontsize=8)
        fig.colorbar(im, ax=a1, label="dB")
        c2, s2, m2 = ind[0.0]
        lim = max(3.0, float(np.nanmax(np.abs(m2))))
        im = _heat(a2, c2, s2, m2, cmap="RdBu_r", vmin=-lim, vmax=lim)
        a2.set_title("healthy bearing: indicator gain against 0 A [dB]", fontsize=8)
        fig.colorbar(im, ax=a2, label="dB")
        fig.suptitle(f"healthy bearing (l = 0), virtual accelerometer noise {noise_rms:g} m/s2 RMS\n"
                     "a letter marks a fault diagnose() reports (IR inner race, OR outer race, B ball)", fontsize=9)
        fig.savefig(out_dir / "amb_gain_healthy.png")
        files.append(out_dir / "amb_gain_healthy.png")
    return files


def _class_marks(df, dent: float) -> np.ndarray:
    """Per (current, speed) of `dent`: the classification abbreviated, "" for none."""
    _, _, cls = value_table(df, dent, "classification")
    return np.vectorize(lambda c: "" if not isinstance(c, str) or c == "none" else _abbrev(c), otypes=[str])(cls)


def _abbrev(cls: str) -> str:
    return {"inner race": "IR", "outer race": "OR", "ball": "B"}.get(cls, cls)


