"""The CWRU test conditions simulated: the 6205 preset at 1797 rpm with each kind of defect, as records that
`ambex diagnose` reads like the measured ones; and the figure that compares the two.

`python -m ambex.bearing.cwru OUT_DIR [CWRU_DIR]` writes one CSV (+ sidecar JSON) per case into OUT_DIR,
diagnoses them and, given the folder of the real records, the figure docs/cwru_sim_vs_real.png.

The plant is the BearingPedestal kernel (the monolithic reference with the AMB off: the CWRU rig has none)
with the 6205 preset. Assumed conditions besides the preset's: an unbalance force F_u = 100 N (twice the
shaft's weight, so that the load turns through the top of the bearing once a revolution, as it must for a
defect at 12 o'clock to be struck at all), defects of 0.007 in (0.1778 mm, the smallest CWRU faults), and
an accelerometer noise floor of 0.05 m/s2 rms (white, seeded), without which a healthy simulated bearing's
varying-compliance lines at BPFO would stand on an exactly zero floor.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from .reference import simulate_reference

CWRU_RPM = 1797.0
FS_HZ = 12_000.0  # the CWRU fault records' sampling rate
DEFECT_LENGTH_M = 0.007 * 0.0254
UNBALANCE_N = 100.0
NOISE_RMS = 0.05  # m/s2
SETTLE_S = 0.2  # the start transient is cut off

#: case name -> (true class, BearingPedestal parameters besides the common ones)
CASES: dict[str, tuple[str, dict]] = {
    "healthy": ("none", {}),
    "inner": ("inner race", {"dent_length": DEFECT_LENGTH_M}),
    "outer_6": ("outer race", {"defect1_kind": 1, "defect1_length": DEFECT_LENGTH_M, "defect1_angle": -math.pi / 2}),
    "outer_12": ("outer race", {"defect1_kind": 1, "defect1_length": DEFECT_LENGTH_M, "defect1_angle": math.pi / 2}),
    "ball": ("ball", {"defect1_kind": 2, "defect1_length": DEFECT_LENGTH_M, "defect1_angle": 0.0}),
}
#: the real record of each kind in shared/data/cwru, for the comparison figure
REAL = {"healthy": "97_Normal_0.mat", "inner": "106_1.mat", "outer_6": "130at6_0.mat", "outer_12": "158_1.mat",
        "ball": "222_0.mat"}


def plant_parameters(case: str) -> dict:
    """The BearingPedestal parameters of a case (set them in an SSP or with `ambex run --set` alike)."""
    return {"bearing": 6205, "shaft_speed": CWRU_RPM, "F_u": UNBALANCE_N, "dent_length": 0.0, "h_max": 5e-6,
            **CASES[case][1]}


def simulate(case: str, duration_s: float = 2.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(time [s], vertical pedestal acceleration a_y_p + sensor noise [m/s2]) of a case, sampled at FS_HZ."""
    r = simulate_reference(None, stop_time=SETTLE_S + duration_s, step_size=1.0 / FS_HZ,
                           overrides={"BearingPedestal": plant_parameters(case), "BiasCurrent": {"enabled": False}})
    keep = r.time >= SETTLE_S - 1e-12
    a = r["BearingPedestal.a_y_p"][keep]
    noise = NOISE_RMS * np.random.default_rng(seed).standard_normal(a.size)
    return r.time[keep], a + noise


def write_record(case: str, out_dir: Path, duration_s: float = 2.0) -> Path:
    """The case as a CSV (time, BearingPedestal.a_y_p) with a sidecar JSON stating its speed."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t, a = simulate(case, duration_s)
    path = out_dir / f"sim_{case}.csv"
    np.savetxt(path, np.column_stack((t, a)), delimiter=",", header="time,BearingPedestal.a_y_p", comments="")
    path.with_suffix(".json").write_text(json.dumps(
        {"parameters": {"BearingPedestal": plant_parameters(case), "shaft_speed_rpm": CWRU_RPM},
         "noise_rms_m_s2": NOISE_RMS, "label": CASES[case][0]}, indent=2))
    return path


def write_labels(out_dir: Path) -> Path:
    path = Path(out_dir) / "labels.csv"
    path.write_text("file,label\n" + "".join(f"sim_{c}.csv,{lab}\n" for c, (lab, _) in CASES.items()))
    return path


def figure(sim_dir: Path, cwru_dir: Path, path: Path) -> Path:
    """Squared envelope spectra of the simulated and the real record per kind, as :func:`diagnose_record` takes them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .. import diagnosis as dg

    fig, axes = plt.subplots(len(CASES), 2, figsize=(12, 2.3 * len(CASES)), dpi=100, sharex=True)
    for row, case in enumerate(CASES):
        sim = np.loadtxt(Path(sim_dir) / f"sim_{case}.csv", delimiter=",", skiprows=1)
        m = dg.load_cwru_mat(Path(cwru_dir) / REAL[case])
        fs_real = 48_000.0 if "normal" in REAL[case].lower() else dg.CWRU_FS
        for col, (x, fs, rpm, title) in enumerate((
                (sim[:, 1], FS_HZ, CWRU_RPM, f"simulated: {case}"),
                (m["DE"], fs_real, m["rpm"] or CWRU_RPM, f"CWRU {REAL[case]}"))):
            r = dg.diagnose_record(x, fs, "6205", rpm / 60.0, speed_is_exact=col == 0)
            d = r.diagnosis
            ff = d.frequencies
            ax = axes[row, col]
            sel = d.freq <= 600
            ax.plot(d.freq[sel], d.spectrum[sel] / np.median(d.spectrum[sel]), color="0.25", lw=0.6)
            for f, color, lab in ((ff.bpfo_hz, "tab:blue", "BPFO"), (ff.bpfi_hz, "tab:red", "BPFI"),
                                  (ff.ball_pass_hz, "tab:purple", "2 BSF")):
                for k in (1, 2, 3):
                    ax.axvline(k * f, color=color, ls="--", lw=0.7, alpha=0.6, label=lab if k == 1 else None)
            ax.set_title(f"{title} ({r.method}) -> {d.classification}", fontsize=9)
            ax.set_yscale("log")
            if row == 0 and col == 0:
                ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("Frequency [Hz]")
    fig.supylabel("squared envelope / median")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "out/cwru_sim")
    for case in CASES:
        print("wrote", write_record(case, out))
    labels = write_labels(out)
    from . import diagnose_cmd
    import argparse

    p = argparse.ArgumentParser()
    diagnose_cmd.add_arguments(p)
    rc = diagnose_cmd.run(p.parse_args([str(out), "--labels", str(labels), "--json", str(out / "confusion.json")]))
    if len(argv) > 1:
        print("wrote", figure(out, Path(argv[1]), Path("docs/cwru_sim_vs_real.png")))
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
