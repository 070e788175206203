"""``ambex paper``: reproduce Fig. 5 of Xu, Zhou, Jin (simulated inner-race fault with and without AMB force).

Runs the shipped default system (BearingPedestal + AmbActuator + BiasCurrent, eqs. 1-26) twice through
the master at 1800 rpm with an inner-race dent of l = 0.2 mm for 1.2 s with H = 5e-5 s: once with the
AMB's bias current of 1 A and once with 0 A (no electromagnetic force).  The vertical pedestal
acceleration between 0.6 s and 1.2 s is envelope-analysed as in the paper's Fig. 5 (c), and the
results are written to an output folder:

    with_amb.csv / .json         run with AMB force (i_bias = 1 A), master's CSV + sidecar
    without_amb.csv / .json      run without AMB force (i_bias = 0 A)
    fig5ab_acceleration.png      Fig. 5 (a), (b): acceleration vs time, same y-scale, with a zoom
    fig5c_envelope.png           Fig. 5 (c): envelope spectra 0-500 Hz, both cases, f_r / BPFI / BPFI +- f_r marked
    envelope_zoom.png            the envelope spectra around BPFI, bin by bin
    summary.json                 numbers: theory, paper, ours, ratios, diagnosis, run metadata

Use from Python with :func:`reproduce`; the CLI wiring is ``add_arguments`` / ``run``.

Envelope settings (why)
-----------------------
Plain Hilbert envelope of the *unfiltered* acceleration, Hann window, no zero padding, no squaring:

* The paper speaks of "the envelope spectrum (Hilbert transform) for the time domain", no band-pass.
* A band-pass in envelope analysis exists to lift the fault-excited resonance above noise and above
  unrelated low-frequency vibration.  The simulated signal has neither: no measurement noise, and after
  the start-up transient about 90 % of its power lies in the contact/pedestal resonances at 300-2000 Hz
  and practically none below 100 Hz (Welch PSD of both cases), i.e. the raw signal already is the
  "carrier" the fault modulates.  A filter would only remove part of that carrier.
* The automatic (kurtogram-like) band of :func:`ambex.diagnosis.diagnose` picks a band from each record
  separately; the two cases could then be demodulated in different bands and their amplitudes would no
  longer be comparable.  The paper's claim is a comparison of amplitudes, so both cases go through the
  identical, fixed chain.  (The auto-band result is reported too, as a cross-check, in summary.json.)
* Hann: its side lobes fall off quickly, so the strong f_r line does not leak into the BPFI region;
  the coherent gain is corrected (amplitudes in m/s^2, see :func:`ambex.diagnosis.envelope_spectrum`).
  BPFI = 176.5 Hz lies 0.1 bin from a bin of the 0.6 s record, so scalloping is negligible.
* The record is 0.6 s as in the paper, giving a resolution of ~1.67 Hz; no zero padding, so each bin is
  an independent estimate and "within one bin" means what it says.
"""
from __future__ import annotations

import argparse
import math
import sys
import time as wallclock
from pathlib import Path

import numpy as np

from .. import diagnosis as dg
from ..engine.observers import strict_json

__all__ = ["reproduce", "add_arguments", "run", "PAPER", "RECORD", "ENVELOPE"]

#: What the paper states (Section 3, Fig. 5; Section 4, Fig. 8) and its scenario.
PAPER = {
    "reference": "Y. Xu, J. Zhou, C. Jin, Modeling and Experiment on Active Magnetic Bearing as Force "
                 "Actuators to Detect Inner Race Fault of Rolling Element Bearing, Fig. 5",
    "shaft_speed_rpm": 1800.0,
    "shaft_hz": 30.0,
    "dent_length_m": 0.2e-3,
    "i_bias_A": 1.0,
    "bpfi_theory_hz": 176.5,      # eq. (27)
    "bpfi_simulated_hz": 176.5,   # Fig. 5 (c)
    "bpfi_measured_hz": 177.7,    # Fig. 8
    "envelope_window_s": [0.6, 1.2],
    "claim": "under the electromagnetic force the vibration amplitude and the envelope peaks at BPFI "
             "and BPFI +- f_r increase clearly",
}

#: Recorded variables of both runs.
RECORD = [
    "BearingPedestal.a_y_p", "BearingPedestal.y_p", "BearingPedestal.y_s", "BearingPedestal.F_by",
    "AmbActuator.F_MY", "AmbActuator.gap1", "AmbActuator.gap2",
]
SIGNAL = "BearingPedestal.a_y_p"

#: Envelope settings used for both cases (see the module docstring for why).
ENVELOPE = {"band": None, "squared": False, "window": "hann"}
#: The classification is made on what an accelerometer would deliver: the simulated acceleration plus
#: white sensor noise of this RMS (0.05 m/s2 = 5 mg over the 10 kHz band, a general-purpose industrial
#: accelerometer), demodulated in the automatically chosen band. Without noise the floor of the envelope
#: spectrum is numerical (~1e-6 m/s2) and a healthy bearing's varying-compliance vibration at BPFO
#: (balls passing the load zone, ~0.02 m/s2) would read as an 80 dB "outer race" fault.
SENSOR_NOISE_RMS = 0.05
SENSOR_NOISE_SEED = 20190101


def measured(x: np.ndarray, noise_rms: float = SENSOR_NOISE_RMS, seed: int = SENSOR_NOISE_SEED) -> np.ndarray:
    """`x` as a virtual accelerometer reports it: plus reproducible white noise of `noise_rms` [m/s2]."""
    return x + noise_rms * np.random.default_rng(seed).standard_normal(x.shape)


def diagnose_measured(x: np.ndarray, fs: float, shaft_hz: float):
    """The fault diagnosis of a simulated signal, through the virtual accelerometer (see SENSOR_NOISE_RMS)."""
    return dg.diagnose(measured(x), fs, shaft_hz, BEARING, band="auto", squared=False, window="hann")


#: Peaks are searched within +- this many bins of the expected frequency.
SEARCH_BINS = 2
BEARING = "61901"

# (key, run name, label, i_bias in A)
CASES = (
    ("without_amb", "without_amb", "without AMB force (i = 0 A)", 0.0),
    ("with_amb", "with_amb", "with AMB force (i = 1 A)", 1.0),
)
COLOURS = {"without_amb": "#1f77b4", "with_amb": "#d62728"}


# ------------------------------------------------------------------------------------------ analysis
def _lines(freq: np.ndarray, amp: np.ndarray, fr: float, bpfi: float) -> dict:
    """Amplitude and frequency of the largest bin within +-SEARCH_BINS of f_r, BPFI, BPFI -+ f_r."""
    df = float(freq[1] - freq[0])
    floor_hw = max(20.0 * df, 0.5 * fr)  # as diagnosis.analyse_families
    out = {}
    for label, f in (("f_r", fr), ("BPFI-f_r", bpfi - fr), ("BPFI", bpfi), ("BPFI+f_r", bpfi + fr)):
        ln = dg.find_line(freq, amp, f, SEARCH_BINS * df, floor_hw, label=label)
        i0 = max(2, int(math.floor((f - SEARCH_BINS * df) / df)))
        i1 = min(amp.size - 1, int(math.ceil((f + SEARCH_BINS * df) / df)))
        ib = i0 + int(np.argmax(amp[i0:i1 + 1]))
        out[label] = {
            "expected_hz": float(f),
            "found_hz": ln.found_hz,             # peak bin refined by parabolic interpolation
            "peak_bin_hz": float(freq[ib]),
            "offset_bins": (ln.found_hz - f) / df,
            "amplitude_m_s2": ln.amplitude,
            "floor_m_s2": ln.floor,              # median around the line, search window excluded
            "snr_db": ln.snr_db,
        }
    return out


def _analyse(res, window: tuple[float, float], fr: float, ff) -> dict:
    w = res.window(*window)
    t = w.time
    x = w[SIGNAL]
    dt = np.diff(t)
    fs = 1.0 / float(np.mean(dt))
    if not np.allclose(dt, dt[0], rtol=1e-6, atol=0.0):
        raise ValueError("the recorded time grid is not uniform")
    freq, amp = dg.envelope_spectrum(x, fs, **ENVELOPE)
    clean = dg.diagnose(x, fs, fr, BEARING, **ENVELOPE)
    diag = diagnose_measured(x, fs, fr)
    full_t, full_x = res.time, res[SIGNAL]
    before = (full_t >= window[0] - 0.3) & (full_t < window[0])
    ir = diag.candidates["inner race"]
    out = {
        "n_samples": int(x.size),
        "fs_hz": fs,
        "resolution_hz": float(freq[1] - freq[0]),
        "acceleration": {
            "rms_m_s2": float(np.sqrt(np.mean(x * x))),
            "peak_m_s2": float(np.max(np.abs(x))),
            "mean_m_s2": float(np.mean(x)),
            # settling check: RMS in the 0.3 s before the window / RMS in the window (1 = steady)
            "rms_before_window_ratio": (float(np.sqrt(np.mean(full_x[before] ** 2)) / np.sqrt(np.mean(x * x)))
                                        if before.any() else None),
        },
        "lines": _lines(freq, amp, fr, ff.bpfi_hz),
        # Through the virtual accelerometer (sensor noise, automatic band): what a user would measure.
        "diagnosis": {
            "classification": diag.classification,
            "threshold_db": diag.threshold_db,
            "indicators_db": {k: _num(v) for k, v in diag.indicators.items()},
            "inner_race_sideband_db": _num(ir.sideband_db),
            "inner_race_lines": [{"label": ln.label, "found_hz": _num(ln.found_hz),
                                  "amplitude_m_s2": _num(ln.amplitude), "snr_db": _num(ln.snr_db)}
                                 for ln in ir.lines],
            "band_hz": list(diag.band) if diag.band else None,
            "sensor_noise_rms_m_s2": SENSOR_NOISE_RMS,
        },
        # The noise-free signal with the Fig. 5 (c) envelope settings: indicators against a numerical floor.
        "diagnosis_noise_free": {
            "classification": clean.classification,
            "indicators_db": {k: _num(v) for k, v in clean.indicators.items()},
            "band_hz": None,
        },
        "amb": {
            "F_MY_mean_N": float(np.mean(w["AmbActuator.F_MY"])) if "AmbActuator.F_MY" in w else None,
            "F_MY_std_N": float(np.std(w["AmbActuator.F_MY"])) if "AmbActuator.F_MY" in w else None,
            "gap1_min_m": float(np.min(w["AmbActuator.gap1"])) if "AmbActuator.gap1" in w else None,
        },
    }
    return out, (freq, amp)


def _num(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v)


def _ratio(a, b):
    return float(a / b) if b else None


# ------------------------------------------------------------------------------------------ figures
def _canvas(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=110, layout="constrained")
    FigureCanvasAgg(fig)  # Agg, without touching pyplot's global backend
    return fig


def _fig_acceleration(path: Path, runs: dict, window, fr: float, bpfi: float) -> None:
    fig = _canvas((12, 7.2))
    gs = fig.add_gridspec(2, 2, width_ratios=(3.2, 1))
    # one y-scale for both panels, set by the settled response (after 0.1 s); the start-up transient is clipped
    settled = max(float(np.max(np.abs(r[SIGNAL][r.time >= 0.1]))) for r in runs.values())
    ylim = 1.12 * settled
    zoom_t0 = window[0] + 0.3
    zoom = (zoom_t0, zoom_t0 + 2.0 / fr)  # two shaft revolutions
    titles = {"without_amb": "(a) bearing without electromagnetic force",
              "with_amb": "(b) bearing with electromagnetic force"}
    ax0 = None
    for row, key in enumerate(("without_amb", "with_amb")):
        r = runs[key]
        t, a = r.time, r[SIGNAL]
        ax = fig.add_subplot(gs[row, 0], sharex=ax0, sharey=ax0)
        ax0 = ax0 or ax
        ax.plot(t, a, lw=0.4, color=COLOURS[key])
        ax.axvspan(*window, color="0.93", zorder=0, lw=0)
        ax.axvspan(*zoom, color="#ffe2a8", zorder=0, lw=0)
        ax.set_ylim(-ylim, ylim)
        ax.set_xlim(t[0], t[-1])
        ax.set_ylabel("vertical pedestal acceleration $a_{y,p}$ (m/s²)")
        ax.set_title(titles[key], loc="left", fontsize=11)
        ax.grid(alpha=0.3)
        m = (t >= window[0]) & (t <= window[1])
        rms = float(np.sqrt(np.mean(a[m] ** 2)))
        ax.text(0.995, 0.96, f"0.6–1.2 s: RMS {rms:.3g} m/s², peak {np.max(np.abs(a[m])):.3g} m/s²",
                transform=ax.transAxes, ha="right", va="top", fontsize=9,
                bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
        early = t < 0.1
        pk = float(np.max(np.abs(a[early])))
        if pk > ylim:
            ax.annotate(f"start-up transient (clipped),\npeak {pk:.3g} m/s²", xy=(0.005, ylim * 0.97),
                        xytext=(0.06, ylim * 0.72), fontsize=8.5, color="0.25",
                        arrowprops=dict(arrowstyle="->", color="0.4"))
        if row == 1:
            ax.set_xlabel("time t (s)")
        else:
            ax.text(np.mean(window), -ylim * 0.93, "grey: envelope window 0.6–1.2 s; yellow: zoom at right",
                    ha="center", fontsize=8.5, color="0.35")
        az = fig.add_subplot(gs[row, 1], sharey=ax0)
        mz = (t >= zoom[0]) & (t <= zoom[1])
        az.plot((t[mz] - zoom[0]) * 1e3, a[mz], lw=0.7, color=COLOURS[key])
        for k in range(int(2.0 / fr * bpfi) + 1):  # ticks one ball pass (1/BPFI) apart
            az.axvline(k / bpfi * 1e3, color="0.75", lw=0.5, ls=":")
        az.set_xlim(0, (zoom[1] - zoom[0]) * 1e3)
        az.set_title(f"zoom: two revolutions from {zoom[0]:.1f} s", fontsize=10, loc="left")
        az.grid(alpha=0.3, axis="y")
        az.tick_params(labelleft=False)
        if row == 1:
            az.set_xlabel(f"t − {zoom[0]:.1f} s (ms); dotted: 1/BPFI apart")
    fig.suptitle("Simulated pedestal vertical vibration, inner-race dent l = 0.2 mm, 1800 rpm (30 Hz) — "
                 "Xu, Zhou, Jin Fig. 5 (a), (b)", fontsize=12)
    fig.savefig(path)


def _markers(ax, fr, bpfi, ymax, labels=True):
    marks = ((fr, "$f_r$"), (bpfi - fr, "BPFI − $f_r$"), (bpfi, "BPFI"), (bpfi + fr, "BPFI + $f_r$"))
    lo, hi = ax.get_xlim()
    for f, name in marks:
        if not lo <= f <= hi:  # (an unclipped label outside would make the layout reserve room for it)
            continue
        ax.axvline(f, color="0.35", lw=0.9, ls="--", zorder=1)
        if labels:
            ax.text(f, ymax, f" {name}\n {f:.1f} Hz", rotation=90, ha="right", va="top", fontsize=8.5,
                    color="0.2", bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.8))


def _fig_envelope(path: Path, spectra: dict, cases: dict, fr: float, bpfi: float, fmax: float = 500.0) -> None:
    fig = _canvas((12, 5.6))
    ax = fig.add_subplot()
    ymax = 0.0
    for key in ("with_amb", "without_amb"):
        f, a = spectra[key]
        m = f <= fmax
        ymax = max(ymax, float(np.max(a[m & (f > 5)])))
        c = cases[key]
        ax.plot(f[m], a[m], lw=1.1, color=COLOURS[key],
                label=f"{c['label']}: BPFI peak {c['lines']['BPFI']['amplitude_m_s2']:.3g} m/s²"
                      f" at {c['lines']['BPFI']['found_hz']:.1f} Hz")
    top = ymax * 1.32
    ax.set_ylim(0, top)
    ax.set_xlim(0, fmax)
    _markers(ax, fr, bpfi, top * 0.99)
    for k in (2, 3):  # higher harmonics, lightly
        if k * bpfi < fmax:
            ax.axvline(k * bpfi, color="0.7", lw=0.7, ls=":")
            ax.text(k * bpfi, top * 0.99, f" {k}×BPFI", rotation=90, ha="right", va="top", fontsize=8, color="0.45")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("envelope amplitude (m/s²)")
    df = float(spectra["with_amb"][0][1] - spectra["with_amb"][0][0])
    ax.set_title(f"(c) envelope spectrum (Hilbert, no band-pass, Hann) of $a_{{y,p}}$, 0.6–1.2 s, "
                 f"resolution {df:.2f} Hz", loc="left", fontsize=11)
    ax.legend(loc="center right", fontsize=9.5, framealpha=0.95)
    ax.grid(alpha=0.3)
    fig.savefig(path)


def _fig_zoom(path: Path, spectra: dict, cases: dict, fr: float, bpfi: float) -> None:
    fig = _canvas((12, 5.0))
    ax = fig.add_subplot()
    lo, hi = bpfi - 1.6 * fr, bpfi + 1.6 * fr
    ymax = 0.0
    for key in ("with_amb", "without_amb"):
        f, a = spectra[key]
        m = (f >= lo) & (f <= hi)
        ymax = max(ymax, float(np.max(a[m])))
        ax.plot(f[m], a[m], "-o", ms=3, lw=1.0, color=COLOURS[key], label=cases[key]["label"])
        for name in ("BPFI-f_r", "BPFI", "BPFI+f_r"):
            ln = cases[key]["lines"][name]
            ax.plot([ln["found_hz"]], [ln["amplitude_m_s2"]], "v", ms=8, mfc="none", mec="k")
    top = ymax * 1.3
    ax.set_ylim(0, top)
    ax.set_xlim(lo, hi)
    _markers(ax, fr, bpfi, top * 0.99)
    df = float(spectra["with_amb"][0][1] - spectra["with_amb"][0][0])
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("envelope amplitude (m/s²)")
    ax.set_title(f"Envelope spectra around BPFI, 0.6–1.2 s: one dot per bin ({df:.3f} Hz)", loc="left", fontsize=11)
    ax.plot([], [], "v", ms=8, mfc="none", mec="k", label=f"peak found within ±{SEARCH_BINS} bins (interpolated)")
    fig.legend(loc="outside lower center", ncols=3, fontsize=9.5, frameon=False)
    ax.grid(alpha=0.3)
    fig.savefig(path)


# ------------------------------------------------------------------------------------------ driver
def _system_path(system_path, quiet: bool, build: str | None = None) -> Path:
    from . import build as builder

    if system_path is None:
        # The shipped system, rebuilt if build/fmus is missing or older than the sources.
        builder.ensure_built(None, quiet=quiet)
        return builder.build_dir(build or builder.DEFAULT_BUILD) / "ambex.ssp"
    if build is not None:
        raise ValueError(f"--build applies to the shipped system only, not to --system {system_path}")
    path = Path(system_path)
    if not path.exists():
        if path.name != "ambex.ssp":
            raise FileNotFoundError(f"system not found: {path}")
        builder.ensure_built(path.parent, quiet=quiet)
    return path


def reproduce(out_dir, system_path=None, stop_time: float = 1.2, step_size: float = 5e-5,
              window: tuple[float, float] = (0.6, 1.2), progress: bool = True, quiet: bool = False,
              algorithm: str = "jacobi", build: str | None = None) -> dict:
    """Run the paper's Fig. 5 scenario with and without AMB force, write CSVs, figures and summary.json.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    system_path : path or None
        SSP of the default system; None: ``build/fmus/ambex.ssp``, built if missing.
    stop_time, step_size : float
        Run length and communication step H, s.
    window : (float, float)
        Time window of the envelope analysis, s.
    progress : bool
        Show the master's progress bar.
    quiet : bool
        Print nothing.
    algorithm : str
        Master algorithm ("jacobi" or "gauss-seidel").
    build : str or None
        FMUs of the shipped system (with `system_path` None): "python" (default) or "native".

    Returns
    -------
    dict
        The summary (also written to ``out_dir/summary.json``).
    """
    from ..engine.run import run_system
    from ..engine.ssp import read_system

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = _system_path(system_path, quiet, build)
    system = read_system(path)
    rpm = PAPER["shaft_speed_rpm"]
    fr = rpm / 60.0
    ff = dg.fault_frequencies(dg.BEARINGS[BEARING], fr)
    if not 0.0 <= window[0] < window[1] <= stop_time:
        raise ValueError(f"the envelope window {window} s must lie within the run, 0 .. {stop_time} s")
    if not (window[1] - window[0]) * fr >= 10:
        raise ValueError("the envelope window must cover at least ten shaft revolutions")

    runs, cases, spectra, meta = {}, {}, {}, {}
    for key, name, label, i_bias in CASES:
        overrides = {"BearingPedestal": {"shaft_speed": rpm, "dent_length": PAPER["dent_length_m"]},
                     "BiasCurrent": {"i_bias": i_bias}}
        if not quiet:
            print(f"running {label}: {stop_time:g} s, H = {step_size:g} s ...", flush=True)
        t0 = wallclock.perf_counter()
        r = run_system(system, stop_time=stop_time, step_size=step_size, algorithm=algorithm, record=RECORD,
                       out_dir=out_dir, run_name=name, overrides=overrides, progress=progress and not quiet)
        elapsed = wallclock.perf_counter() - t0
        runs[key] = r
        c, spectra[key] = _analyse(r, window, fr, ff)
        c["label"] = label
        c["i_bias_A"] = i_bias
        cases[key] = c
        meta[key] = {
            "csv": str(out_dir / f"{name}.csv"),
            "sidecar": str(out_dir / f"{name}.json"),
            "completed": r.completed,
            "rows": int(r.data.shape[0]),
            "wall_time_s": r.metadata.get("wall_time_s"),
            "wall_time_with_setup_s": elapsed,
            "real_time_factor": r.metadata.get("real_time_factor"),
            "algorithm": r.metadata.get("algorithm"),
            "step_size_s": r.metadata.get("step_size"),
            "stop_time_s": r.metadata.get("stop_time"),
            "warnings": r.metadata.get("warnings", []),
        }

    files = {"fig5ab": out_dir / "fig5ab_acceleration.png", "fig5c": out_dir / "fig5c_envelope.png",
             "zoom": out_dir / "envelope_zoom.png", "summary": out_dir / "summary.json"}
    _fig_acceleration(files["fig5ab"], runs, window, fr, ff.bpfi_hz)
    _fig_envelope(files["fig5c"], spectra, cases, fr, ff.bpfi_hz)
    _fig_zoom(files["zoom"], spectra, cases, fr, ff.bpfi_hz)

    w, wo = cases["with_amb"], cases["without_amb"]
    ind = lambda c: c["diagnosis"]["indicators_db"]["inner race"]  # noqa: E731
    summary = {
        "paper": PAPER,
        "theory": {
            "bearing": BEARING, "equation": "eq. (27), BPFI = N f_r / 2 (1 + d/D cos alpha)",
            "shaft_hz": fr, "bpfi_hz": ff.bpfi_hz, "bpfo_hz": ff.bpfo_hz, "bsf_hz": ff.bsf_hz, "ftf_hz": ff.ftf_hz,
        },
        "scenario": {
            "system": str(path), "shaft_speed_rpm": rpm, "dent_length_m": PAPER["dent_length_m"],
            "i_bias_A": {k: cases[k]["i_bias_A"] for k in cases}, "stop_time_s": stop_time,
            "step_size_s": step_size, "algorithm": algorithm, "window_s": list(window), "signal": SIGNAL,
        },
        "envelope": {**ENVELOPE, "nfft": "record length (no zero padding)",
                     "resolution_hz": w["resolution_hz"], "n_samples": w["n_samples"], "fs_hz": w["fs_hz"],
                     "search_halfwidth_bins": SEARCH_BINS,
                     "amplitude_unit": "m/s2 (envelope amplitude, Hann coherent gain corrected)"},
        "cases": cases,
        "amplification_with_over_without": {
            "rms_ratio": _ratio(w["acceleration"]["rms_m_s2"], wo["acceleration"]["rms_m_s2"]),
            "peak_ratio": _ratio(w["acceleration"]["peak_m_s2"], wo["acceleration"]["peak_m_s2"]),
            "bpfi_amplitude_ratio": _ratio(w["lines"]["BPFI"]["amplitude_m_s2"], wo["lines"]["BPFI"]["amplitude_m_s2"]),
            "bpfi_minus_fr_amplitude_ratio": _ratio(w["lines"]["BPFI-f_r"]["amplitude_m_s2"],
                                                    wo["lines"]["BPFI-f_r"]["amplitude_m_s2"]),
            "bpfi_plus_fr_amplitude_ratio": _ratio(w["lines"]["BPFI+f_r"]["amplitude_m_s2"],
                                                   wo["lines"]["BPFI+f_r"]["amplitude_m_s2"]),
            "fr_amplitude_ratio": _ratio(w["lines"]["f_r"]["amplitude_m_s2"], wo["lines"]["f_r"]["amplitude_m_s2"]),
            "inner_race_indicator_diff_db": ind(w) - ind(wo),
        },
        "paper_vs_ours": [
            {"quantity": "BPFI, theory eq. (27) (Hz)", "paper": PAPER["bpfi_theory_hz"], "ours": ff.bpfi_hz},
            {"quantity": "BPFI, simulated (Hz)", "paper": PAPER["bpfi_simulated_hz"],
             "ours": {k: cases[k]["lines"]["BPFI"]["found_hz"] for k in cases}},
            {"quantity": "BPFI, measured (Hz)", "paper": PAPER["bpfi_measured_hz"], "ours": None},
            {"quantity": "shaft frequency peak (Hz)", "paper": 30.0,
             "ours": {k: cases[k]["lines"]["f_r"]["found_hz"] for k in cases}},
            {"quantity": "BPFI peak higher with AMB force", "paper": True,
             "ours": w["lines"]["BPFI"]["amplitude_m_s2"] > wo["lines"]["BPFI"]["amplitude_m_s2"]},
            {"quantity": "vibration amplitude higher with AMB force", "paper": True,
             "ours": w["acceleration"]["rms_m_s2"] > wo["acceleration"]["rms_m_s2"]},
        ],
        "runs": meta,
        "files": {k: str(v) for k, v in files.items()},
    }
    files["summary"].write_text(strict_json(summary))
    if not quiet:
        print(format_table(summary))
    return summary


def format_table(s: dict) -> str:
    """The short terminal summary of a :func:`reproduce` result."""
    w, wo = s["cases"]["with_amb"], s["cases"]["without_amb"]
    amp = s["amplification_with_over_without"]
    rows = [("", "without AMB", "with AMB", "with/without")]

    def add(name, f, ratio=None):
        rows.append((name, f(wo), f(w), ratio if ratio is not None else ""))

    add("accel RMS (m/s2)", lambda c: f"{c['acceleration']['rms_m_s2']:.4g}", f"{amp['rms_ratio']:.2f}x")
    add("accel peak (m/s2)", lambda c: f"{c['acceleration']['peak_m_s2']:.4g}", f"{amp['peak_ratio']:.2f}x")
    for name, key, rk in (("f_r", "f_r", "fr_amplitude_ratio"), ("BPFI-f_r", "BPFI-f_r", "bpfi_minus_fr_amplitude_ratio"),
                          ("BPFI", "BPFI", "bpfi_amplitude_ratio"), ("BPFI+f_r", "BPFI+f_r", "bpfi_plus_fr_amplitude_ratio")):
        exp = w["lines"][key]["expected_hz"]
        add(f"{name} {exp:.1f} Hz: found (Hz)", lambda c, k=key: f"{c['lines'][k]['found_hz']:.2f}")
        add("  envelope amp (m/s2)", lambda c, k=key: f"{c['lines'][k]['amplitude_m_s2']:.4g}", f"{amp[rk]:.2f}x")
    add("inner-race indicator (dB)", lambda c: f"{c['diagnosis']['indicators_db']['inner race']:.1f}",
        f"{amp['inner_race_indicator_diff_db']:+.1f} dB")
    add("classification", lambda c: c["diagnosis"]["classification"])
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    lines = ["Xu, Zhou, Jin Fig. 5: 1800 rpm (f_r = 30 Hz), l = 0.2 mm, envelope of a_y_p over "
             f"{s['scenario']['window_s'][0]:g}-{s['scenario']['window_s'][1]:g} s, "
             f"resolution {s['envelope']['resolution_hz']:.3f} Hz"]
    for k, r in enumerate(rows):
        lines.append("  " + r[0].ljust(widths[0]) + "  " + "  ".join(r[i].rjust(widths[i]) for i in (1, 2, 3)))
        if k == 0:
            lines.append("  " + "-" * (sum(widths) + 6))
    th = s["theory"]["bpfi_hz"]
    lines.append(f"BPFI: eq. (27) {th:.2f} Hz; paper {PAPER['bpfi_simulated_hz']} Hz simulated, "
                 f"{PAPER['bpfi_measured_hz']} Hz measured; ours {w['lines']['BPFI']['found_hz']:.2f} Hz (with AMB)")
    r = s["runs"]
    lines.append(f"runs: {r['without_amb']['wall_time_s']:.1f} s + {r['with_amb']['wall_time_s']:.1f} s wall "
                 f"({r['with_amb']['algorithm']}, H = {r['with_amb']['step_size_s']:g} s); "
                 f"files in {Path(s['files']['summary']).parent}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------ CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``paper`` options to `parser`."""
    parser.add_argument("--out", type=Path, default=Path("out/paper"), help="output folder (default: out/paper)")
    parser.add_argument("--system", type=Path, default=None,
                        help="SSP of the default system (default: build/fmus/ambex.ssp, built if missing)")
    parser.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"), default="jacobi",
                        help="master algorithm (default: jacobi)")
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    parser.add_argument("--build", choices=("python", "native"), default=None,
                        help="FMUs of the shipped system: python (pythonfmu, the default) or native (C, "
                             "build/fmus/native)")


def run(args) -> int:
    """``ambex paper``: 0 when done, 1 if a run stopped on an FMU error, 2 for a bad option or file."""
    from ..engine.fmi import ComponentError
    from ..engine.run import SimulationError

    if args.build is not None and args.system is not None:
        print(f"ambex paper: --build applies to the shipped system only, not to --system {args.system}",
              file=sys.stderr)
        return 2
    try:
        reproduce(args.out, system_path=args.system, algorithm=args.algorithm, progress=not args.quiet,
                  quiet=args.quiet, build=args.build)
    except SimulationError as exc:
        print(f"ambex paper: stopped: {exc}", file=sys.stderr)
        return 1
    except (ValueError, KeyError, ComponentError) as exc:
        print(f"ambex paper: {exc.args[0] if isinstance(exc, KeyError) and exc.args else exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # --out not writable, --system missing, ...
        print(f"ambex paper: {exc}", file=sys.stderr)
        return 2
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ambex paper", description="Reproduce Fig. 5 of Xu, Zhou, Jin.")
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
