"""``ambex paper``: the Fig. 5 reproduction on the simulated default system (about 15 s in all).

One module-scoped run of :func:`ambex.paper.reproduce` (two 1.2 s co-simulations, figures, summary) is shared
by the tests; a third 1.2 s run of a healthy bearing checks that the inner-race signature comes from the dent.
"""
from __future__ import annotations

import argparse
import csv
import json
import math

import pytest

from ambex import diagnosis as dg
from ambex.bearing import paper

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
BPFI_PAPER = 176.5  # Hz, the paper's simulated BPFI (= eq. 27)
FR = 30.0  # Hz
#: A line counts as "found" if it stands at least this far above the local floor (median of the
#: envelope spectrum within +-33 Hz, search window excluded).  The simulated lines stand 35-45 dB
#: above it; 20 dB is far above anything that spectral leakage or numerical noise could produce.
LINE_MARGIN_DB = 20.0


@pytest.fixture(scope="module")
def system_path(fmu_dir):
    from ambex.bearing.systems import write_default_ssp

    return write_default_ssp(fmu_dir)


@pytest.fixture(scope="module")
def result(tmp_path_factory, system_path):
    out = tmp_path_factory.mktemp("paper")
    summary = paper.reproduce(out, system_path=system_path, progress=False, quiet=True)
    return out, summary


@pytest.fixture(scope="module")
def healthy(system_path):
    """A healthy bearing (dent_length = 0) with AMB force, diagnosed with the same envelope settings."""
    from ambex.engine.run import run_system
    from ambex.engine.ssp import read_system

    r = run_system(read_system(system_path), stop_time=1.2, step_size=5e-5, record=[paper.SIGNAL],
                   overrides={"BearingPedestal": {"dent_length": 0.0}, "BiasCurrent": {"i_bias": 1.0}})
    w = r.window(0.6, 1.2)
    x = w[paper.SIGNAL]
    return {"measured": paper.diagnose_measured(x, 1.0 / 5e-5, FR),
            "noise_free": dg.diagnose(x, 1.0 / 5e-5, FR, "61901", **paper.ENVELOPE)}


CASES = ("with_amb", "without_amb")


# ----------------------------------------------------------------------------------------- spectrum
def test_theory_bpfi(result):
    _, s = result
    assert s["theory"]["bpfi_hz"] == pytest.approx(BPFI_PAPER, abs=0.05)


def test_resolution_of_the_window(result):
    _, s = result
    df = s["envelope"]["resolution_hz"]
    assert df == pytest.approx(1.0 / 0.6, rel=1e-3)  # 0.6 s window
    assert s["envelope"]["band"] is None


@pytest.mark.parametrize("case", CASES)
def test_bpfi_peak_within_one_bin(result, case):
    _, s = result
    df = s["envelope"]["resolution_hz"]
    line = s["cases"][case]["lines"]["BPFI"]
    assert abs(line["found_hz"] - BPFI_PAPER) <= df, line
    assert abs(line["peak_bin_hz"] - BPFI_PAPER) <= df, line
    assert line["snr_db"] >= LINE_MARGIN_DB, line


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("label, expected", [("f_r", FR), ("BPFI-f_r", BPFI_PAPER - FR), ("BPFI+f_r", BPFI_PAPER + FR)])
def test_shaft_line_and_sidebands_found(result, case, label, expected):
    _, s = result
    df = s["envelope"]["resolution_hz"]
    line = s["cases"][case]["lines"][label]
    assert abs(line["found_hz"] - expected) <= df, line
    assert line["snr_db"] >= LINE_MARGIN_DB, line


def test_amb_force_amplifies_the_fault_signature(result):
    """The paper's claim: clearly larger vibration and BPFI peaks under the electromagnetic force."""
    _, s = result
    w, wo = s["cases"]["with_amb"], s["cases"]["without_amb"]
    amp = s["amplification_with_over_without"]
    assert w["lines"]["BPFI"]["amplitude_m_s2"] > wo["lines"]["BPFI"]["amplitude_m_s2"]
    assert w["diagnosis"]["indicators_db"]["inner race"] > wo["diagnosis"]["indicators_db"]["inner race"]
    assert w["acceleration"]["rms_m_s2"] > wo["acceleration"]["rms_m_s2"]
    # "clear increase": at least a factor 2 in amplitude and 3 dB in the indicator (measured: ~4x, ~5 dB)
    assert amp["bpfi_amplitude_ratio"] >= 2.0
    assert amp["inner_race_indicator_diff_db"] >= 3.0
    for k in ("BPFI-f_r", "BPFI+f_r"):
        assert w["lines"][k]["amplitude_m_s2"] > wo["lines"][k]["amplitude_m_s2"]


def test_classification_with_amb_is_inner_race(result):
    _, s = result
    d = s["cases"]["with_amb"]["diagnosis"]
    assert d["classification"] == "inner race"
    assert d["indicators_db"]["inner race"] >= d["threshold_db"]


def test_window_is_settled(result):
    """The start-up transient has died out before the envelope window."""
    _, s = result
    for case in CASES:
        assert s["cases"][case]["acceleration"]["rms_before_window_ratio"] == pytest.approx(1.0, abs=0.05)


# ----------------------------------------------------------------------------------------- healthy
def test_healthy_bearing_is_classified_none(result, healthy):
    """Through the virtual accelerometer a healthy bearing (l = 0, with AMB force) shows no fault."""
    _, s = result
    d = healthy["measured"]
    assert d.classification == "none"
    assert max(d.indicators[c] for c in ("inner race", "outer race", "ball")) < d.threshold_db
    # ... while the same sensor sees the dent clearly, with and without AMB force.
    for case in CASES:
        assert s["cases"][case]["diagnosis"]["classification"] == "inner race"
        assert s["cases"][case]["diagnosis"]["indicators_db"]["inner race"] > d.threshold_db + 10.0


def test_noise_free_healthy_bearing_shows_varying_compliance_not_a_dent(healthy):
    """Without sensor noise the floor is numerical: the healthy bearing's only line family is the
    varying-compliance vibration at BPFO = 123.5 Hz (balls passing the load zone), no inner-race signature."""
    d = healthy["noise_free"]
    assert d.indicators["inner race"] < d.threshold_db
    ln = d.line("outer race", "1xBPFO")
    assert abs(ln.found_hz - d.frequencies.bpfo_hz) <= d.resolution_hz
    assert d.frequencies.bpfo_hz == pytest.approx(123.5, abs=1e-9)


# ----------------------------------------------------------------------------------------- files
def test_files_written(result):
    out, s = result
    for name in ("fig5ab_acceleration.png", "fig5c_envelope.png", "envelope_zoom.png"):
        data = (out / name).read_bytes()
        assert len(data) > 10_000, name
        assert data[:8] == PNG_SIGNATURE, name
    rows = int(round(1.2 / 5e-5)) + 1
    for run in ("with_amb", "without_amb"):
        with open(out / f"{run}.csv", newline="") as f:
            reader = csv.reader(f)
            header = next(reader)
            n = sum(1 for _ in reader)
        assert n == rows
        for var in ("BearingPedestal.a_y_p", "BearingPedestal.y_p", "BearingPedestal.F_by", "AmbActuator.F_MY",
                    "AmbActuator.gap1", "AmbActuator.gap2"):
            assert var in header
        meta = json.loads((out / f"{run}.json").read_text())
        assert meta["completed"] is True
        assert meta["rows"] == rows
    bias = {run: json.loads((out / f"{run}.json").read_text())["parameters"]["BiasCurrent"]["i_bias"]
            for run in ("with_amb", "without_amb")}
    assert bias == {"with_amb": 1.0, "without_amb": 0.0}


def test_summary_json(result):
    out, s = result
    on_disk = json.loads((out / "summary.json").read_text())
    for key in ("paper", "theory", "scenario", "envelope", "cases", "amplification_with_over_without",
                "paper_vs_ours", "runs", "files"):
        assert key in on_disk, key
    for case in CASES:
        c = on_disk["cases"][case]
        assert set(c["lines"]) == {"f_r", "BPFI-f_r", "BPFI", "BPFI+f_r"}
        for key in ("rms_m_s2", "peak_m_s2"):
            assert math.isfinite(c["acceleration"][key]) and c["acceleration"][key] > 0
        assert c["diagnosis"]["classification"] in ("none", *dg.CANDIDATES)
        run = on_disk["runs"][case]
        assert run["completed"] is True and run["algorithm"] == "jacobi" and run["step_size_s"] == 5e-5
        assert run["wall_time_s"] > 0
    # the recorded AMB force: a static pull with 1 A, none with 0 A
    assert on_disk["cases"]["with_amb"]["amb"]["F_MY_mean_N"] < -1.0
    assert on_disk["cases"]["without_amb"]["amb"]["F_MY_mean_N"] == 0.0


def test_terminal_table(result):
    _, s = result
    text = paper.format_table(s)
    assert "BPFI" in text and "inner race" in text and "with AMB" in text


# ----------------------------------------------------------------------------------------- CLI, building
def test_cli_refuses_an_algorithm_the_paper_run_does_not_offer(capsys):
    p = argparse.ArgumentParser(prog="ambex paper")
    paper.add_arguments(p)
    with pytest.raises(SystemExit) as info:
        p.parse_args(["--algorithm", "coupled"])  # the combined plant needs no sub-stepping: not offered
    assert info.value.code == 2
    assert "invalid choice: 'coupled'" in capsys.readouterr().err


def test_missing_default_system_is_built(tmp_path):
    path = tmp_path / "fmus" / "ambex.ssp"
    assert paper._system_path(path, quiet=True) == path
    assert path.is_file()
    for name in ("BearingPedestal.fmu", "AmbActuator.fmu", "BiasCurrent.fmu"):
        assert (path.parent / name).is_file()
    with pytest.raises(FileNotFoundError):
        paper._system_path(tmp_path / "elsewhere.ssp", quiet=True)


def test_cli_paper_writes_the_files(system_path, tmp_path):
    """`ambex paper` as the README's first command runs it (here on the session's FMUs)."""
    from ambex.cli import main
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--system", str(system_path), "--quiet"]) == 0
    for name in ("fig5ab_acceleration.png", "fig5c_envelope.png", "envelope_zoom.png", "summary.json",
                 "with_amb.csv", "with_amb.json", "without_amb.csv", "without_amb.json"):
        assert (out / name).stat().st_size > 0, name
    s = json.loads((out / "summary.json").read_text())
    assert s["cases"]["with_amb"]["diagnosis"]["classification"] == "inner race"
