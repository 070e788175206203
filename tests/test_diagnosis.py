"""Tests for ambex.diagnosis: kinematics, envelope scaling, synthetic and CWRU diagnosis."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from ambex.diagnosis import (
    BEARINGS,
    DEFAULT_THRESHOLD_DB,
    geometry_from_pitch,
    diagnose,
    envelope_spectrum,
    fault_frequencies,
    load_cwru_mat,
    select_band,
)


def cwru_dir() -> Path | None:
    env = os.environ.get("AMBEX_CWRU_DIR")
    cands = [Path(env)] if env else []
    cands.append(Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cwru")
    for c in cands:
        if c.is_dir():
            return c
    return None


def cwru_file(name: str) -> Path:
    d = cwru_dir()
    if d is None or not (d / name).is_file():
        pytest.skip(f"CWRU record {name} not found (looked in $AMBEX_CWRU_DIR and ../shared/data/cwru)")
    return d / name


# ---------------------------------------------------------------- kinematics
def test_bpfi_61901_at_1800_rpm():
    ff = fault_frequencies(BEARINGS["61901"], 1800 / 60)
    # 10/2 * 30 Hz * (1 + 3.18/18) = 176.5 Hz
    assert abs(ff.bpfi_hz - 176.5) < 0.05
    r = 3.18 / 18
    assert ff.bpfo_hz == pytest.approx(150 * (1 - r), rel=1e-12)
    assert ff.ftf_hz == pytest.approx(15 * (1 - r), rel=1e-12)
    assert ff.bsf_hz == pytest.approx(18 / (2 * 3.18) * 30 * (1 - r * r), rel=1e-12)
    assert ff.ball_pass_hz == pytest.approx(2 * ff.bsf_hz)


def test_6205_orders_match_cwru_table():
    ff = fault_frequencies(BEARINGS["6205-2RS"], 1.0)
    o = ff.orders()
    for key, ref in {"bpfi": 5.4152, "bpfo": 3.5848, "ftf": 0.39828}.items():
        assert o[key] == pytest.approx(ref, rel=1e-3), key
    # The CWRU table's "BSF" 4.7135 is the ball-defect rate D/d (1 - r^2) = 2 x the spin
    # frequency D/(2d) (1 - r^2) that fault_frequencies() calls bsf.
    assert ff.ball_pass_hz == pytest.approx(4.7135, rel=1e-3)
    assert ff.bsf_hz == pytest.approx(4.7135 / 2, rel=1e-3)


def test_geometry_validation():
    with pytest.raises(ValueError):
        geometry_from_pitch(9, 0.05, 0.04)


# ---------------------------------------------------------------- envelope scaling
FS = 10_000.0
N = 10_000  # 1 s -> 1 Hz bins
A, M, FC = 2.0, 0.4, 2000.0


def am(fm: float) -> np.ndarray:
    t = np.arange(N) / FS
    return A * (1 + M * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * FC * t)


def peak_near(f, a, f0, halfwidth=2.0):
    sel = np.abs(f - f0) <= halfwidth
    return a[sel].max()


@pytest.mark.parametrize("window", ["hann", "boxcar"])
def test_envelope_am_on_bin(window):
    f, a = envelope_spectrum(am(50.0), FS, window=window)
    assert f[1] - f[0] == pytest.approx(1.0)
    assert peak_near(f, a, 50.0) == pytest.approx(A * M, rel=0.02)


def test_envelope_am_with_bandpass():
    f, a = envelope_spectrum(am(50.0), FS, band=(1500.0, 2500.0))
    assert peak_near(f, a, 50.0) == pytest.approx(A * M, rel=0.02)


@pytest.mark.parametrize(
    "window, scallop",
    [
        ("hann", math.sin(math.pi / 2) / (math.pi / 2) / 0.75),  # 0.849, -1.42 dB
        ("boxcar", math.sin(math.pi / 2) / (math.pi / 2)),  # 0.637, -3.92 dB
        ("flattop", 1.0),
    ],
)
def test_envelope_am_half_bin_scalloping(window, scallop):
    f, a = envelope_spectrum(am(50.5), FS, window=window)
    assert peak_near(f, a, 50.5) == pytest.approx(A * M * scallop, rel=0.02)


def test_squared_envelope_scaling():
    # (A(1 + m cos))^2 = A^2 (1 + m^2/2) + 2 A^2 m cos + (A^2 m^2 / 2) cos 2
    f, a = envelope_spectrum(am(50.0), FS, squared=True)
    assert peak_near(f, a, 50.0) == pytest.approx(2 * A**2 * M, rel=0.02)
    assert peak_near(f, a, 100.0) == pytest.approx(A**2 * M**2 / 2, rel=0.02)


# ---------------------------------------------------------------- synthetic faults
def burst_train(fs, duration, rate, shaft_hz=None, mod=0.0, fc=3000.0, tau=1.5e-3, noise=0.5, seed=0):
    """Decaying fc ringing repeated at `rate` Hz, optionally amplitude-modulated at shaft_hz."""
    rng = np.random.default_rng(seed)
    n = int(round(fs * duration))
    x = np.zeros(n)
    tt = np.arange(int(8 * tau * fs)) / fs
    burst = np.exp(-tt / tau) * np.sin(2 * np.pi * fc * tt)
    for t0 in np.arange(0.0, duration, 1.0 / rate):
        i = int(round(t0 * fs))
        g = 1.0 + mod * np.cos(2 * np.pi * shaft_hz * t0) if shaft_hz else 1.0
        seg = g * burst[: n - i]
        x[i : i + seg.size] += seg
    return x + noise * rng.standard_normal(n)


PAPER_FS = 20_000.0
PAPER_FR = 30.0


@pytest.mark.parametrize("duration", [0.6, 1.2])
def test_synthetic_inner_race(duration):
    ff = fault_frequencies(BEARINGS["61901"], PAPER_FR)
    x = burst_train(PAPER_FS, duration, ff.bpfi_hz, shaft_hz=PAPER_FR, mod=0.5)
    d = diagnose(x, PAPER_FS, PAPER_FR, "61901")
    df = d.resolution_hz
    assert df == pytest.approx(1 / duration)
    assert d.classification == "inner race"
    assert d.band[0] < 3000.0 < d.band[1]
    bpfi = d.line("inner race", "1xBPFI")
    assert abs(bpfi.found_hz - 176.5) <= df
    for label, f0 in (("1xBPFI-fr", 146.5), ("1xBPFI+fr", 206.5)):
        sb = d.line("inner race", label)
        assert abs(sb.found_hz - f0) <= df, label
        assert sb.snr_db > DEFAULT_THRESHOLD_DB, label
    shaft = d.line("shaft", "1xfr")
    assert abs(shaft.found_hz - PAPER_FR) <= df
    assert shaft.snr_db > DEFAULT_THRESHOLD_DB
    ind = d.indicators
    assert ind["inner race"] > max(ind["outer race"], ind["ball"]) + 6
    json.dumps(d.to_dict())


def test_synthetic_outer_race():
    ff = fault_frequencies(BEARINGS["61901"], PAPER_FR)
    x = burst_train(PAPER_FS, 1.2, ff.bpfo_hz)
    d = diagnose(x, PAPER_FS, PAPER_FR, "61901")
    assert d.classification == "outer race"
    assert abs(d.line("outer race", "1xBPFO").found_hz - ff.bpfo_hz) <= d.resolution_hz


def test_synthetic_outer_race_cwru_like():
    fr = 1796 / 60
    ff = fault_frequencies(BEARINGS["6205-2RS"], fr)
    x = burst_train(12_000.0, 4.0, ff.bpfo_hz, fc=3500.0, noise=0.5, seed=3)
    d = diagnose(x, 12_000.0, fr, "6205-2RS")
    assert d.classification == "outer race"
    assert abs(d.line("outer race", "2xBPFO").found_hz - 2 * ff.bpfo_hz) <= 2 * d.resolution_hz


@pytest.mark.parametrize("fs, duration, bearing", [(20_000.0, 0.6, "61901"), (12_000.0, 10.0, "6205-2RS")])
def test_white_noise_is_none(fs, duration, bearing):
    for seed in range(3):
        x = np.random.default_rng(seed).standard_normal(int(fs * duration))
        d = diagnose(x, fs, 30.0, bearing)
        assert d.classification == "none", d.indicators
        assert all(v < DEFAULT_THRESHOLD_DB for v in d.indicators.values())


def test_select_band_finds_resonance():
    ff = fault_frequencies(BEARINGS["61901"], PAPER_FR)
    x = burst_train(PAPER_FS, 0.6, ff.bpfo_hz, fc=6000.0, noise=0.3)
    band, table = select_band(x, PAPER_FS, min_bandwidth_hz=1500.0)
    assert band[0] < 6000.0 < band[1]
    assert len(table) > 3


# ---------------------------------------------------------------- CWRU records
CWRU_FS = 12_000.0


def cwru_diagnosis(name):
    m = load_cwru_mat(cwru_file(name))
    assert m["fs"] == CWRU_FS
    return m, diagnose(m["DE"], CWRU_FS, m["rpm"] / 60.0, "6205-2RS")


def slip_tolerance(d, f_hz):
    # nominal speed known to ~0.5 % (measured deviation in these records <= 0.35 %) plus one bin
    return 0.005 * f_hz + d.resolution_hz


def test_cwru_keys():
    m = load_cwru_mat(cwru_file("130at6_0.mat"))
    assert m["keys"] == {"DE": "X130_DE_time", "FE": "X130_FE_time", "BA": "X130_BA_time", "rpm": "X130RPM"}
    assert m["rpm"] == 1796.0
    assert m["DE"].ndim == 1 and m["DE"].size > 100_000


def test_cwru_106_inner_race():
    m, d = cwru_diagnosis("106_1.mat")
    assert m["rpm"] == 1772.0
    print(d.indicators)
    assert d.classification == "inner race"
    ff = d.frequencies
    l1 = d.line("inner race", "1xBPFI")
    assert abs(l1.found_hz - ff.bpfi_hz) <= slip_tolerance(d, ff.bpfi_hz)
    assert abs(d.line("inner race", "2xBPFI").found_hz - 2 * l1.found_hz) <= 2 * d.resolution_hz
    for label in ("1xBPFI-fr", "1xBPFI+fr"):
        assert d.line("inner race", label).snr_db > DEFAULT_THRESHOLD_DB
    assert d.indicators["inner race"] > d.indicators["outer race"] + 10


def test_cwru_130_outer_race():
    m, d = cwru_diagnosis("130at6_0.mat")
    print(d.indicators)
    assert d.classification == "outer race"
    ff = d.frequencies
    l1 = d.line("outer race", "1xBPFO")
    assert abs(l1.found_hz - ff.bpfo_hz) <= slip_tolerance(d, ff.bpfo_hz)
    assert d.indicators["outer race"] > d.indicators["inner race"] + 10


def test_cwru_118_ball_is_reported_honestly():
    # Ball faults in the CWRU set are known to be hard to see in an envelope spectrum.
    # On this record (DE, 0 hp) the method finds no clear BSF / 2*BSF family (ball
    # indicator about 8 dB, below the threshold); the strongest family is BPFO
    # (about 22 dB, lines at 107.7 / 215.4 / 323.1 Hz, i.e. the same 0.3 % above
    # nominal BPFO as in the outer-race record 130), so it reports "outer race".
    # This test records that finding instead of pretending the ball fault is detected.
    _, d = cwru_diagnosis("118_0.mat")
    print(d.classification, d.indicators)
    ball = d.candidates["ball"]
    assert math.isfinite(ball.indicator_db)
    assert d.to_dict()["indicators_db"]["ball"] == pytest.approx(ball.indicator_db)
    assert d.classification in ("ball", "outer race", "none")
    if d.classification != "ball":
        assert ball.indicator_db < d.indicators[d.classification]
