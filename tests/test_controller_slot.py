"""Bringing one's own controller into the controller slot (issue 14): name mapping, unit conversion by an SSP
LinearTransformation, optional sensor connections, bad mappings refused before t = 0, the saved system."""
from __future__ import annotations

import re
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from ambex import IncompatibleComponent, load_system
from ambex.bearing.systems import write_default_ssp
from ambex.cli import main as ambex
from ambex.engine.execution import Execution
from ambex.engine.run import run_system
from ambex.engine.ssp import read_system

from fmu_factory import build_test_fmu

# A PD controller as a partner's tool might export it: its own port names and units, outputs declared before
# inputs, the parameters last. {x_unit}/{i_unit} and the scales turn it into the same law in other units.
CONTROLLER = '''
from ambex_fmukit import Fmi2Slave


class {name}(Fmi2Slave):
    model_description = "Test controller: PD on the horizontal rotor position, bias +- control current"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in {order}:
            getattr(self, "_declare_" + name)()
        self._out = (1.0, 1.0)

    def _declare_top(self):
        self.output("{top}", "Coil current of the top-left magnet", "{i_unit}", depends_on=("{x}", "{v}"),
                    getter=lambda: self._out[0] * {i_scale})

    def _declare_bottom(self):
        self.output("{bottom}", "Coil current of the other magnet", "{i_unit}", depends_on=("{x}", "{v}"),
                    getter=lambda: self._out[1] * {i_scale})

    def _declare_x(self):
        self.input("{x}", 0.0, "Measured position", "{x_unit}")

    def _declare_v(self):
        self.input("{v}", 0.0, "Measured velocity", "m/s")

    def _declare_gains(self):
        self.parameter("gain_p", 3.0e4, "Proportional gain", "A/m")
        self.parameter("gain_d", 50.0, "Derivative gain", "A.s/m")

    def initialize(self):
        self.on_inputs_set()

    def on_inputs_set(self):
        ic = self.gain_p * (self.{x} / {x_scale}) + self.gain_d * self.{v}
        self._out = (1.0 + ic, 1.0 - ic)

    def step(self, t, h):
        pass
'''
SLOT_NAMES = dict(top="i1", bottom="i2", x="dx", v="v_dx", order=["top", "bottom", "x", "v", "gains"])
PARTNER_NAMES = dict(top="coil_top", bottom="coil_bot", x="x_meas", v="v_meas", order=["gains", "v", "bottom", "x", "top"])
MAP = ["--map", "i1=coil_top", "--map", "i2=coil_bot", "--map", "dx=x_meas", "--map", "v_dx=v_meas"]
SI = dict(i_unit="A", i_scale=1.0, x_unit="m", x_scale=1.0)
MILLI = dict(i_unit="mA", i_scale=1000.0, x_unit="mm", x_scale=1000.0)
STOP = "0.01"
PLANT = ["BearingPedestal.a_y_p", "BearingPedestal.dx_sp", "BearingPedestal.y_s", "AmbActuator.F_MX",
         "AmbActuator.F_MY"]


@pytest.fixture(scope="module")
def ssp(fmu_dir):
    return write_default_ssp(fmu_dir)


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    out = tmp_path_factory.mktemp("controllers")
    return {key: build_test_fmu(CONTROLLER.format(name=name, **names, **units), name, out)
            for key, name, names, units in (("slot", "SlotNamed", SLOT_NAMES, SI),
                                            ("partner", "PartnerNamed", PARTNER_NAMES, SI),
                                            ("milli", "PartnerMilli", PARTNER_NAMES, MILLI))}


def _run(ssp, out, *args):
    code = ambex(["run", str(ssp), "--stop-time", STOP, "--out", str(out), "--quiet", *args])
    return code, load_csv(out / "results.csv") if code == 0 else None


def load_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, comments="#")
    return {name: data[:, k] for k, name in enumerate(header)}


def test_a_controller_with_its_own_names_mapped_in_gives_the_same_numbers_bit_for_bit(ssp, controllers, tmp_path):
    code, same = _run(ssp, tmp_path / "slot", "--replace", f"BiasCurrent={controllers['slot']}")
    assert code == 0
    code, mapped = _run(ssp, tmp_path / "partner", "--replace", f"BiasCurrent={controllers['partner']}", *MAP)
    assert code == 0
    for column in PLANT:
        np.testing.assert_array_equal(mapped[column], same[column])
    np.testing.assert_array_equal(mapped["BiasCurrent.coil_top"], same["BiasCurrent.i1"])
    # The controller did act: the currents moved with the rotor, away from the 1 A of both coils.
    assert np.ptp(same["BiasCurrent.i1"]) > 1e-3


def test_biascurrent_keeps_working_and_the_sensor_signals_it_does_not_read_are_reported(ssp, fmu_paths, capsys):
    sim = load_system(ssp)
    offered = {c.dst_var for c in sim.system.connections if c.dst == "BiasCurrent" and c.optional}
    assert offered == {"dx", "dy", "v_dx", "v_dy"}
    res = sim.run(stop_time=0.002, record=["BiasCurrent.i1"])
    assert sorted(res.metadata["optional_connections_not_wired"]) == sorted(
        f"BearingPedestal.{s} -> BiasCurrent.{d}" for s, d in (("dx_sp", "dx"), ("dy_sp", "dy"),
                                                             ("v_dx_sp", "v_dx"), ("v_dy_sp", "v_dy")))
    assert np.all(res["BiasCurrent.i1"] == 1.0)
    sim.replace("BiasCurrent", fmu_paths["PdController"])  # reads dx and v_dx, not dy and v_dy
    assert sorted(n.split("optional connection ")[1].split(" not")[0] for n in sim.notes) == [
        "BearingPedestal.dy_sp -> BiasCurrent.dy", "BearingPedestal.v_dy_sp -> BiasCurrent.v_dy"]


@pytest.mark.parametrize("args, variable, says", [
    (["--map", "i1=coil_middle"], "coil_middle", "has no variable"),                       # unknown name, new FMU
    (["--map", "i9=coil_top"], "i9", "connects or sets no variable"),                    # unknown name, system
    (MAP[:-2] + ["--map", "v_dx=coil_top"], "coil_top", "causality is 'output'"),          # wrong causality
    (MAP[:4] + ["--map", "dx=v_meas", "--map", "v_dx=x_meas"], "v_meas", "unit 'm'"),      # unit not convertible
    (MAP[:-2], "v_meas", "driven by no connection"),                                       # open input
])
def test_bad_mappings_are_one_line_errors_naming_the_variable_before_t0(ssp, controllers, tmp_path, capsys, args,
                                                                         variable, says):
    out = tmp_path / "run"
    code = ambex(["run", str(ssp), "--stop-time", STOP, "--out", str(out), "--quiet",
                  "--replace", f"BiasCurrent={controllers['partner']}", *args])
    err = capsys.readouterr().err.strip()
    print(err)
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("ambex run: ")
    assert variable in err and says in err
    assert not (out / "results.csv").exists()  # refused before t = 0


def test_scale_only_units_go_through_a_linear_transformation_same_numbers_in_both_loops(
        ssp, controllers, tmp_path, capsys):
    """The controller in mA and mm: mapped in, its connections get factors 1e-3 (currents) and 1e3 (position);
    the plant then moves as with the SI controller (to rounding), the C loop routes the transformation bit for bit
    as the Python loop, and the saved SSP carries it so that it reads back and reruns identically."""
    saved = tmp_path / "milli.ssp"
    code, milli = _run(ssp, tmp_path / "milli", "--replace", f"BiasCurrent={controllers['milli']}", *MAP,
                       "--save-ssp", str(saved))
    assert code == 0
    code, si = _run(ssp, tmp_path / "si", "--replace", f"BiasCurrent={controllers['partner']}", *MAP)
    for column in PLANT:
        np.testing.assert_allclose(milli[column], si[column], rtol=1e-9, atol=1e-12 * np.max(np.abs(si[column])))
    np.testing.assert_allclose(milli["BiasCurrent.coil_top"], 1000.0 * si["BiasCurrent.coil_top"], rtol=1e-12)

    system = read_system(saved)
    factors = {(c.src_var, c.dst_var): c.transformation.factor for c in system.connections if c.transformation}
    assert factors == {("coil_top", "i1"): 1e-3, ("coil_bot", "i2"): 1e-3, ("dx_sp", "x_meas"): 1e3}
    ssd = zipfile.ZipFile(saved).read("SystemStructure.ssd").decode()
    assert ssd.count('suppressUnitConversion="true"') == 3  # SSP tools must not convert the units a second time
    fast = run_system(system, stop_time=0.01, record=PLANT)
    slow = run_system(system, stop_time=0.01, record=PLANT, native=False)
    assert fast.metadata["executor"] == "native" and slow.metadata["executor"] == "python"
    np.testing.assert_array_equal(fast.data, slow.data)
    np.testing.assert_array_equal(fast["AmbActuator.F_MY"], milli["AmbActuator.F_MY"])


def test_the_saved_system_opens_in_libcosim_which_applies_the_transformations(ssp, controllers, tmp_path):
    """The Python API's replace with a mapping, saved as SSP: libcosim (another SSP importer) reads the mapped
    connections and their LinearTransformations and computes what ambex's textbook Jacobi computes."""
    from ambex.hosts.libcosim import run_libcosim

    sim = load_system(ssp)
    sim.replace("BiasCurrent", controllers["milli"], {"i1": "coil_top", "i2": "coil_bot", "dx": "x_meas",
                                                      "v_dx": "v_meas"})
    saved = sim.save_ssp(tmp_path / "partner.ssp")
    rec = [("AmbActuator", "i1"), ("AmbActuator", "F_MY"), ("BearingPedestal", "dx_sp"), ("BiasCurrent", "x_meas")]
    lc = run_libcosim(saved, 0.01, 5e-5, rec)
    ours = sim.run(stop_time=0.01, algorithm="jacobi-classic", record=[f"{c}.{v}" for c, v in rec])
    for c, v in rec:
        x = ours[f"{c}.{v}"]  # equal to rounding (libcosim may round factor * value + offset its own way)
        np.testing.assert_allclose(lc[f"{c}.{v}"], x, rtol=1e-12, atol=1e-12 * np.max(np.abs(x)))
    assert np.ptp(lc["AmbActuator.i1"]) > 1e-3  # the controller acted, through currents converted from mA


def test_ambex_connect_writes_the_mapped_system_without_running_it(ssp, controllers, tmp_path, capsys):
    saved = tmp_path / "partner.ssp"
    assert ambex(["connect", str(ssp), "--replace", f"BiasCurrent={controllers['partner']}", *MAP, "-o", str(saved),
                  "--quiet"]) == 0
    code, direct = _run(ssp, tmp_path / "direct", "--replace", f"BiasCurrent={controllers['partner']}", *MAP)
    code, reread = _run(saved, tmp_path / "reread")
    assert code == 0
    for column in PLANT + ["BiasCurrent.coil_top"]:
        np.testing.assert_array_equal(reread[column], direct[column])
    capsys.readouterr()
    assert ambex(["connect", str(ssp), "--replace", f"BiasCurrent={controllers['partner']}", *MAP[:-2], "-o",
                  str(tmp_path / "open.ssp")]) == 2  # nothing drives v_meas: refused, nothing written
    err = capsys.readouterr().err.strip().splitlines()
    assert "BiasCurrent.v_meas" in err[-1] and not (tmp_path / "open.ssp").exists()


def test_a_scale_mismatch_without_transformation_is_refused_with_the_factor_or_converted_as_ssp_says(
        ssp, controllers, tmp_path):
    """Built by hand (Python), a connection mA -> A without a LinearTransformation is refused, naming the factor
    to put on it; read from an SSD whose connection does not suppress unit conversion, SSP's own rule applies
    and the reader converts by the units' factor."""
    sim = load_system(ssp)
    sim.replace("BiasCurrent", controllers["milli"], {"i1": "coil_top", "i2": "coil_bot", "dx": "x_meas",
                                                      "v_dx": "v_meas"})
    bare = replace(sim.system, connections=[replace(c, transformation=None) for c in sim.system.connections])
    with pytest.raises(IncompatibleComponent, match=r"unit 'mA' of BiasCurrent\.coil_top does not match unit 'A'"
                                                    r" of AmbActuator\.i1; they differ by a scale only: put an SSP "
                                                    r"LinearTransformation factor = 0\.001"):
        Execution(bare)

    saved = sim.save_ssp(tmp_path / "milli.ssp")
    folder = tmp_path / "plain"
    with zipfile.ZipFile(saved) as z:
        z.extractall(folder)
    ssd = (folder / "SystemStructure.ssd").read_text()
    ssd = re.sub(r'\s*<ssc:LinearTransformation [^>]*/>', "", ssd).replace(' suppressUnitConversion="true"', "")
    (folder / "SystemStructure.ssd").write_text(ssd)
    factors = {(c.src_var, c.dst_var): c.transformation.factor
               for c in read_system(folder).connections if c.transformation}
    assert factors == {("coil_top", "i1"): 1e-3, ("coil_bot", "i2"): 1e-3, ("dx_sp", "x_meas"): 1e3}


def test_transformations_on_held_routes_of_the_coupled_algorithm_agree_in_both_loops(fmu_dir):
    """The split plant's bearing force into the pedestal through an identity LinearTransformation: the coupled
    algorithm's trapezoidal hold applies it (OP_MEAN_LINEAR in C), with the numbers of the plain route."""
    from ambex.bearing.systems import split_system
    from ambex.engine.structure import LinearTransformation

    plain = split_system(fmu_dir)
    identity = replace(plain, connections=[replace(c, transformation=LinearTransformation(1.0, 0.0))
                                           if c.dst == "Pedestal" else c for c in plain.connections])
    rec = ["Pedestal.a_y_p", "Bearing.F_by"]
    fast = run_system(identity, stop_time=0.005, algorithm="coupled", record=rec)
    slow = run_system(identity, stop_time=0.005, algorithm="coupled", record=rec, native=False)
    assert fast.metadata["executor"] == "native" and slow.metadata["executor"] == "python"
    np.testing.assert_array_equal(fast.data, slow.data)
    np.testing.assert_array_equal(fast.data, run_system(plain, stop_time=0.005, algorithm="coupled", record=rec).data)


def test_a_unit_conversion_goes_with_the_fmu_it_was_made_for(ssp, controllers):
    """Swapping the mA controller back out for the A one removes the factors put on for its units."""
    sim = load_system(ssp)
    sim.replace("BiasCurrent", controllers["milli"], {"i1": "coil_top", "i2": "coil_bot", "dx": "x_meas",
                                                      "v_dx": "v_meas"})
    assert sum(c.transformation is not None for c in sim.system.connections) == 3
    sim.replace("BiasCurrent", controllers["partner"])  # the names are mapped already
    assert all(c.transformation is None for c in sim.system.connections)
    sim.replace("BiasCurrent", controllers["slot"], {"coil_top": "i1", "coil_bot": "i2", "x_meas": "dx",
                                                     "v_meas": "v_dx"})
    res = sim.run(stop_time=0.002, record=["BiasCurrent.i1"])
    assert np.all(np.abs(res["BiasCurrent.i1"] - 1.0) < 0.1)  # amperes, not a thousand times more or less
