"""The bearing preset on Pedestal.fmu (issue 11): `bearing` = 6205 gives the CWRU rig's pedestal, stated in
ambex_model.presets as m_p = 10 kg, K_p = 1e8 N/m, c_p = 1.6e4 N s/m; a value the user sets wins; one
unqualified `bearing=6205` sets the whole split system.

Every test here runs against the Python (pythonfmu) and the native (C) build; see conftest.py.
"""
from __future__ import annotations

import cmath
import math
import re

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

import ambex
from ambex.bearing.reference import rms
from ambex.bearing.systems import write_default_ssp, write_split_ssp
from ambex.cli import main
from ambex.engine.ssp import read_system
from ambex_model.presets import PRESETS

from conftest import FMI2_ERROR

FMU_BUILDS = ("python", "native")

# The 6205 preset's pedestal as the presets module states it (assumptions, not measured), and Table 2's.
M_6205, K_6205, C_6205 = 10.0, 1e8, 1.6e4
M_S_6205, C_S_6205 = 5.0, 400.0  # the shaft's mass and the bearing's damping
M_61901, K_61901, C_61901 = 2.0, 1.5e7, 3000.0
G = 9.81
H = 5e-5
PRESETS_TEXT = "61901 or 6205 (the presets: 61901 = "


def natural_frequency(m_kg: float, k_n_per_m: float) -> float:
    return math.sqrt(k_n_per_m / m_kg) / (2.0 * math.pi)


def rk4_gain(m_kg: float, k_n_per_m: float, c_n_s_per_m: float, h_s: float) -> float:
    """|R(lambda h)| of classical RK4 (R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24) for the faster mode of
    m x'' + c x' + k x = 0; the step h is stable while it is <= 1."""
    root = cmath.sqrt(c_n_s_per_m ** 2 - 4.0 * m_kg * k_n_per_m)
    return max(abs(sum(z ** n / math.factorial(n) for n in range(5)))
               for z in ((-c_n_s_per_m + s * root) / (2.0 * m_kg) * h_s for s in (1, -1)))


def test_the_preset_states_what_this_module_assumes():
    assert (PRESETS[6205]["m_p"], PRESETS[6205]["K_p"], PRESETS[6205]["c_p"]) == (M_6205, K_6205, C_6205)
    assert (PRESETS[6205]["m_s"], PRESETS[6205]["c_s"]) == (M_S_6205, C_S_6205)
    assert (PRESETS[61901]["m_p"], PRESETS[61901]["K_p"], PRESETS[61901]["c_p"]) == (M_61901, K_61901, C_61901)
    assert C_6205 / (2.0 * math.sqrt(M_6205 * K_6205)) == pytest.approx(0.25, abs=0.005)  # damping ratio


def test_natural_frequency_follows_the_preset_and_the_user_value_wins(fmu_paths, open_fmu):
    """f_n = sqrt(K_p / m_p) / (2 pi): 503.29 Hz for the 6205's pedestal, 435.9 Hz for Table 2's."""
    path = fmu_paths["Pedestal"]
    assert open_fmu(path, {"bearing": 6205}).get("f_n") == pytest.approx(natural_frequency(M_6205, K_6205),
                                                                         rel=1e-12)
    assert natural_frequency(M_6205, K_6205) == pytest.approx(503.29, abs=0.005)
    assert open_fmu(path).get("f_n") == pytest.approx(natural_frequency(M_61901, K_61901), rel=1e-12)
    # K_p set by the user: the preset gives m_p only
    assert open_fmu(path, {"bearing": 6205, "K_p": 2.5e8}).get("f_n") == pytest.approx(
        natural_frequency(M_6205, 2.5e8), rel=1e-12)


def test_static_equilibrium_of_the_6205_pedestal(fmu_paths, open_fmu):
    """Under a constant F_by the pedestal settles at y_p = (F_by - m_p g) / K_p with the 6205's m_p, K_p:
    20 ms is 10 periods of 1/f_n, the transient decays by exp(-zeta 2 pi f_n t) ~ 1e-7."""
    f_by = -50.0
    ped = open_fmu(fmu_paths["Pedestal"], {"bearing": 6205})
    ped.set(F_by=f_by)
    assert ped.get("a_y_p") == pytest.approx(f_by / M_6205 - G, rel=1e-12)  # eq. (21) at rest
    for _ in range(400):
        ped.step(H)
    assert ped.get("y_p") == pytest.approx((f_by - M_6205 * G) / K_6205, rel=1e-5)
    assert abs(ped.get("v_y_p")) < 1e-9 and abs(ped.get("a_y_p")) < 1e-3


def test_python_and_native_pedestal_agree_under_the_6205_preset(python_fmu_dir, native_fmu_dir, open_fmu):
    """The same f_n and the same motion towards the equilibrium at every step (to 1e-9 relative, as the
    other native-vs-Python comparisons), under a force that changes every step."""
    runs = []
    for folder in (python_fmu_dir, native_fmu_dir):
        ped = open_fmu(folder / "Pedestal.fmu", {"bearing": 6205})
        rows = [ped.get("f_n")]
        for k in range(200):
            ped.set(F_by=-50.0 + 10.0 * math.sin(0.3 * k))
            ped.step(H)
            rows += ped.get_reals(["y_p", "v_y_p", "a_y_p"])
        runs.append(np.array(rows))
    assert runs[0][0] == pytest.approx(natural_frequency(M_6205, K_6205), rel=1e-12)
    assert np.all(np.abs(runs[1] - runs[0]) <= 1e-9 * np.abs(runs[0]))


@pytest.mark.parametrize("model, h, modes", [("Pedestal", 1e-3, (M_6205, K_6205, C_6205)),
                                             ("BearingPedestal", 1e-3, (M_6205, K_6205, C_6205)),
                                             ("Bearing", 0.05, (M_S_6205, 0.0, C_S_6205))])
def test_stability_check_uses_the_preset_values(fmu_paths, open_fmu, model, h, modes):
    """RK4's stability limit on the internal step follows the preset: the FMU refuses h and names the limit
    of the 6205's linear modes (pedestal m_p, K_p, c_p; for Bearing the shaft's m_s, c_s), which is where
    |R(lambda h)| crosses 1; the 61901's limit is another. The default h_max = 5e-6 s is stable for both."""
    for m, k, c in ((M_61901, K_61901, C_61901), (M_6205, K_6205, C_6205)):
        assert rk4_gain(m, k, c, 5e-6) <= 1.0
    refused = open_fmu(fmu_paths[model], {"bearing": 6205, "h_max": h})
    with pytest.raises(FMICallException) as exc:
        refused.step(h)
    assert exc.value.status == FMI2_ERROR
    message = next(m for m in refused.log.errors() if f"internal step h = {h!r} s is outside its allowed range" in m)
    limit = float(re.search(r"<= ([0-9.e+-]+) s", message).group(1))
    assert rk4_gain(*modes, limit * (1 - 1e-4)) <= 1.0 < rk4_gain(*modes, limit * (1 + 1e-4))
    if model == "Pedestal":  # 1 ms: stable for Table 2's pedestal, not for the 6205's
        assert "K_p = 100000000.0 N/m" in message
        assert rk4_gain(M_61901, K_61901, C_61901, h) < 1.0 < rk4_gain(M_6205, K_6205, C_6205, h)
        ok = open_fmu(fmu_paths[model], {"h_max": h})
        ok.step(h)
        assert ok.log.errors() == []
    defaults = open_fmu(fmu_paths[model], {"bearing": 6205})
    defaults.step(H)
    assert defaults.log.errors() == []


@pytest.mark.parametrize("model, value", [("Pedestal", 1234), ("Pedestal", 10000), ("Bearing", 1234),
                                          ("BearingPedestal", 10000)])
def test_unknown_preset_is_an_error_naming_the_presets(fmu_paths, open_fmu, model, value):
    """Below the smallest preset number or between the two: refused when set, with fmi2Error and a message
    naming `bearing` and the presets; the value is not taken and the instance goes on with the 61901."""
    inst = open_fmu(fmu_paths[model], initialize=False, instance_name="inst")
    inst.setup()
    inst.enter_init()
    with pytest.raises(FMICallException) as exc:
        inst.set(bearing=value)
    assert exc.value.status == FMI2_ERROR
    assert any(f"inst: bearing = {value} is outside its allowed range: {PRESETS_TEXT}" in m
               for m in inst.log.errors())
    inst.exit_init()
    inst.step(H)
    assert inst.get("bearing") == 61901
    if model == "Pedestal":
        assert inst.get("f_n") == pytest.approx(natural_frequency(M_61901, K_61901), rel=1e-12)


def test_split_system_with_the_6205_agrees_with_the_monolithic_plant(fmu_dir):
    """`bearing` set once, unqualified: it goes to Bearing and Pedestal of the split system (coupled) and to
    BearingPedestal of the combined one (Jacobi, same H); a_y_p over the last 25 ms agrees as in
    test_split.py's paper case (RMS and waveform within 2 %)."""
    split, combined = ambex.load_system(write_split_ssp(fmu_dir)), ambex.load_system(write_default_ssp(fmu_dir))
    assert split.set("bearing", 6205) == ["Bearing", "Pedestal"]
    assert combined.set("bearing", "6205") == ["BearingPedestal"]
    a = split.run(stop_time=0.05, step_size=H, algorithm="coupled",
                  record=["Pedestal.a_y_p", "Pedestal.y_p", "AmbActuator.F_MY"])
    ref = combined.run(stop_time=0.05, step_size=H, record=["BearingPedestal.a_y_p", "BearingPedestal.y_p"])
    x, y = a.window(0.025, 0.05)["Pedestal.a_y_p"], ref.window(0.025, 0.05)["BearingPedestal.a_y_p"]
    assert len(x) == len(y) == 501
    print(f"6205 split/coupled: RMS error {abs(rms(x) / rms(y) - 1):.3%}, time-domain error "
          f"{rms(x - y) / rms(y):.3%}")
    assert abs(rms(x) / rms(y) - 1.0) < 0.02 and rms(x - y) / rms(y) < 0.02
    # the 6205's pedestal indeed: eqs. (19) + (21) averaged, K_p <y_p> = -(m_s + m_p) g + <F_MY>
    w = a.window(0.025, 0.05)
    load = (PRESETS[6205]["m_s"] + M_6205) * G - float(np.mean(w["AmbActuator.F_MY"]))
    print(f"mean y_p {np.mean(w['Pedestal.y_p']):.6g} m, -load/K_p {-load / K_6205:.6g} m")
    assert float(np.mean(w["Pedestal.y_p"])) == pytest.approx(-load / K_6205, rel=0.02)


def test_cli_set_without_component_goes_to_every_component_that_has_it(fmu_dir, tmp_path, capsys):
    out = tmp_path / "split6205.ssp"
    assert main(["connect", str(write_split_ssp(fmu_dir)), "--set", "bearing=6205", "--set",
                 "Pedestal.K_p=2e8", "-o", str(out), "--quiet"]) == 0
    params = {c.name: c.parameters for c in read_system(out).components}
    assert params["Bearing"]["bearing"] == params["Pedestal"]["bearing"] == 6205
    assert params["Pedestal"]["K_p"] == 2e8
    assert "bearing" not in params["AmbActuator"] and "bearing" not in params["BiasCurrent"]
    capsys.readouterr()
    assert main(["connect", str(write_split_ssp(fmu_dir)), "--set", "bearings=6205", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no component has a parameter 'bearings'" in err
