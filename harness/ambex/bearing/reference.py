"""The monolithic reference: plant and AMB integrated as one ODE in this process, no FMU boundary.

The AMB force of eqs. (23)-(26) is evaluated at every RK4 stage from the current state, where a
co-simulation holds it for a communication step; comparing the two measures what the coupling costs.
Column names match the co-simulated default system ("BearingPedestal.a_y_p", ...).
"""
from __future__ import annotations

import math
import time as wallclock

import numpy as np
from ambex_model import dynamics as dyn
from ambex_model.amb import bias_current
from ambex_model.catalog import AMB_OUTPUTS, PLANT_OUTPUTS
from ambex_model.parameters import AMB_DEFAULTS, PLANT_DEFAULTS, amb_from_named, plant_from_named

from ..engine.observers import Results
from ..engine.structure import SystemStructure

PLANT_COLUMNS = [name for name, *_ in PLANT_OUTPUTS]
AMB_COLUMNS = ["F_MX", "F_MY"]
UNITS = {name: unit for name, _, unit, _ in PLANT_OUTPUTS + AMB_OUTPUTS}  # the FMUs declare the same


def _params(system: SystemStructure | None, name: str, overrides: dict | None) -> dict:
    values = {}
    if system is not None:
        try:
            values.update(system.component(name).parameters)
        except KeyError:
            pass
    values.update((overrides or {}).get(name, {}))
    return values


def simulate_reference(system: SystemStructure | None = None, *, stop_time: float = 1.2, step_size: float = 5e-5,
                       start_time: float = 0.0, overrides: dict[str, dict] | None = None) -> Results:
    """Integrate the paper's model monolithically and sample it every `step_size` seconds.

    Parameters come from the components named BearingPedestal, AmbActuator and BiasCurrent of `system`
    (if given), then `overrides` ({"BearingPedestal": {"dent_length": 0.0}, ...}); the rest are the
    paper's values. The internal RK4 step is the plant's h_max (default 5e-6 s).
    """
    plant_values = _params(system, "BearingPedestal", overrides)
    amb_values = _params(system, "AmbActuator", overrides)
    bias = {"i_bias": 1.0, "t_on": 0.0, "enabled": True, **_params(system, "BiasCurrent", overrides)}
    plant = plant_from_named({k: v for k, v in plant_values.items() if k in PLANT_DEFAULTS})
    amb = amb_from_named({k: v for k, v in amb_values.items() if k in AMB_DEFAULTS})
    h_max = float(plant_values.get("h_max", 5e-6))
    n_sub, h = dyn.substeps(step_size, h_max)
    n_steps = int(round((stop_time - start_time) / step_size))

    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(plant.geometry.n_balls)
    y = np.array([plant_values.get("x_s0", 0.0), plant_values.get("y_s0", 0.0), plant_values.get("x_p0", 0.0),
                  plant_values.get("y_p0", 0.0), 0.0, 0.0, 0.0, 0.0])
    out = np.zeros(dyn.O_SIZE)
    data = np.empty((n_steps + 1, 1 + len(PLANT_COLUMNS) + len(AMB_COLUMNS)))

    def current(t):
        return bias_current(t, bias["i_bias"], bias["t_on"], bool(bias["enabled"]))

    def record(k, t):
        data[k, 0] = t
        data[k, 1:9] = y
        data[k, 9:13] = out[:4]
        data[k, 13] = y[0] - y[2]
        data[k, 14] = y[1] - y[3]
        data[k, 15] = out[dyn.O_FMX]
        data[k, 16] = out[dyn.O_FMY]

    wall0 = wallclock.perf_counter()
    i0 = current(start_time)
    amb_vec = dyn.pack_amb(amb, i0, i0)
    dyn.advance(y, start_time, 0, h, p, defects, balls, amb_vec, 0.0, 0.0, out)
    record(0, start_time)
    for k in range(n_steps):
        t = start_time + k * step_size
        amb_vec[dyn.A_I1] = amb_vec[dyn.A_I2] = current(t)
        status = dyn.advance(y, t, n_sub, h, p, defects, balls, amb_vec, 0.0, 0.0, out)
        if status != 0:
            reason = "the state stopped being finite" if status == 1 else "an AMB air gap closed"
            raise RuntimeError(f"monolithic reference: {reason} between t = {t!r} s and {t + step_size!r} s")
        record(k + 1, start_time + (k + 1) * step_size)
    wall = wallclock.perf_counter() - wall0
    columns = ["time"] + [f"BearingPedestal.{c}" for c in PLANT_COLUMNS] + [f"AmbActuator.{c}" for c in AMB_COLUMNS]
    units = {"time": "s", **{c: UNITS[c.partition(".")[2]] for c in columns[1:]}}
    meta = {"algorithm": "monolithic", "step_size": step_size, "internal_step": h, "start_time": start_time,
            "stop_time": stop_time, "completed": True, "wall_time_s": wall,
            "parameters": {"BearingPedestal": plant_values, "AmbActuator": amb_values, "BiasCurrent": bias}}
    return Results(columns, data, units, meta)


def rms(x: np.ndarray) -> float:
    return float(math.sqrt(np.mean(np.square(x))))
