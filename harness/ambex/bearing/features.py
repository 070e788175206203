"""The bearing features of one sweep case: what `ambex paper` reports for one run, as one table row.

Computed on one recorded signal (default the pedestal's vertical acceleration) over the analysis window
[window_start, stop]:

- acceleration RMS and peak [m/s2];
- envelope amplitudes [m/s2] at f_r, BPFI, BPFI -+ f_r, BPFO, BSF, with the chain of the paper's Fig. 5 (c)
  (`paper.ENVELOPE`: Hilbert envelope of the unfiltered signal, Hann), searched as `ambex paper` does;
- the fault indicators [dB], the inner-race sideband level and the classification of `diagnosis.diagnose`
  (automatic band).

With `noise_rms` > 0 every feature is computed on the signal as the virtual accelerometer reports it
(`paper.measured`: white noise of that RMS, reproducible by `noise_seed`); with 0 on the model's signal,
whose envelope floor is numerical (see paper.SENSOR_NOISE_RMS for why the classification then over-reads).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

from .. import diagnosis as dg
from . import paper

#: Envelope lines reported as features: name -> (label in paper._lines, or a fault frequency attribute).
_PAPER_LINES = {"fr": "f_r", "bpfi": "BPFI", "bpfi_minus_fr": "BPFI-f_r", "bpfi_plus_fr": "BPFI+f_r"}
_OTHER_LINES = {"bpfo": "bpfo", "bsf": "bsf"}
_CANDIDATES = {"inner_race": "inner race", "outer_race": "outer race", "ball": "ball", "shaft": "shaft"}


@dataclass(frozen=True)
class BearingFeatures:
    """Feature function for `ambex.sweep` (see ambex.sweep.api for the protocol)."""

    signal: str = paper.SIGNAL
    #: The parameter that gives the shaft speed [rpm] (the system's value if the case does not vary it).
    shaft_speed: str = "BearingPedestal.shaft_speed"
    window_start: float = 0.6
    noise_rms: float = 0.0
    noise_seed: int = paper.SENSOR_NOISE_SEED
    bearing: str = paper.BEARING

    def signals(self) -> list[str]:
        return [self.signal]

    def settings(self) -> dict:
        return asdict(self)

    def check(self, start: float, stop: float) -> None:
        if not start <= self.window_start < stop:
            raise ValueError(f"the analysis window starts at {self.window_start:g} s, outside the run "
                             f"({start:g} to {stop:g} s); choose --window-start within it")
        if not (math.isfinite(self.noise_rms) and self.noise_rms >= 0):
            raise ValueError(f"noise RMS = {self.noise_rms!r} m/s2 must be >= 0")
        if self.bearing not in dg.BEARINGS:
            raise ValueError(f"bearing {self.bearing!r}: one of {', '.join(dg.BEARINGS)}")

    def columns(self) -> dict[str, str]:
        cols = {"shaft_hz": "float64", "rms_m_s2": "float64", "peak_m_s2": "float64"}
        for name in (*_PAPER_LINES, *_OTHER_LINES):
            cols[f"env_{name}_m_s2"] = "float64"
        cols["env_bpfi_found_hz"] = "float64"
        cols["env_bpfi_snr_db"] = "float64"
        for name in _CANDIDATES:
            cols[f"indicator_{name}_db"] = "float64"
        cols.update({"sideband_inner_race_db": "float64", "classification": "string", "band_low_hz": "float64",
                     "band_high_hz": "float64", "resolution_hz": "float64", "n_samples": "int64"})
        return cols

    def __call__(self, results) -> dict:
        w = results.window(self.window_start, float(results.time[-1]))
        t, x = w.time, w[self.signal]
        fs = 1.0 / float(np.mean(np.diff(t)))
        if self.noise_rms > 0:
            x = paper.measured(x, self.noise_rms, self.noise_seed)
        fr = _shaft_rpm(results, self.shaft_speed) / 60.0
        ff = dg.fault_frequencies(dg.BEARINGS[self.bearing], fr)
        freq, amp = dg.envelope_spectrum(x, fs, **paper.ENVELOPE)
        lines = paper._lines(freq, amp, fr, ff.bpfi)
        df = float(freq[1] - freq[0])
        out = {"shaft_hz": fr, "rms_m_s2": float(np.sqrt(np.mean(x * x))), "peak_m_s2": float(np.max(np.abs(x))),
               "resolution_hz": df, "n_samples": int(x.size)}
        for name, label in _PAPER_LINES.items():
            out[f"env_{name}_m_s2"] = lines[label]["amplitude_m_s2"]
        out["env_bpfi_found_hz"] = lines["BPFI"]["found_hz"]
        out["env_bpfi_snr_db"] = lines["BPFI"]["snr_db"]
        for name, attr in _OTHER_LINES.items():
            f = getattr(ff, attr)
            # The same search as paper._lines (+- SEARCH_BINS bins, the floor half-width of analyse_families).
            ln = dg.find_line(freq, amp, f, paper.SEARCH_BINS * df, max(20.0 * df, 0.5 * fr), label=name)
            out[f"env_{name}_m_s2"] = ln.amplitude
        diag = dg.diagnose(x, fs, fr, self.bearing, band="auto", squared=False, window="hann")
        for name, cand in _CANDIDATES.items():
            out[f"indicator_{name}_db"] = _finite(diag.candidates[cand].indicator_db)
        out["sideband_inner_race_db"] = _finite(diag.candidates["inner race"].sideband_db)
        out["classification"] = diag.classification
        out["band_low_hz"], out["band_high_hz"] = diag.band if diag.band else (None, None)
        return out


def _finite(v):
    return float(v) if v is not None and math.isfinite(v) else None


def _shaft_rpm(results, name: str) -> float:
    comp, _, var = name.partition(".")
    value = results.metadata.get("parameters", {}).get(comp, {}).get(var)
    if value is None:
        value = _start_value(results.metadata["components"][comp]["fmu"], var)
    return float(value)


@lru_cache(maxsize=16)
def _start_value(fmu_path: str, var: str) -> float:
    from fmpy import read_model_description
    for v in read_model_description(fmu_path, validate=False).modelVariables:
        if v.name == var:
            return float(v.start)
    raise KeyError(f"{fmu_path} has no variable {var!r} for the shaft speed")
