"""SSP 1.0 export/import and libcosim interop, using small stand-in FMUs.

The stand-ins are built with pythonfmu into a temporary folder.  pythonfmu
FMUs share one interpreter (and ``sys.modules``) inside a process, so every
stand-in script gets a module name unique to this test session.
"""

from __future__ import annotations

import hashlib
import shutil
import textwrap
import uuid
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from ambex.engine.structure import Component, Connection, DefaultExperiment, SystemStructure
from ambex.engine import ssp as ssp_mod
from ambex.engine.ssp import read_system, write_ssd, write_ssp

pytest.importorskip("pythonfmu")

TAG = uuid.uuid4().hex[:8]

# ----------------------------------------------------------------- stand-ins
_HEADER = "from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real, Integer, Boolean, String\n\n\n"

_SCRIPTS = {
    # i1 = i0 + di, i2 = i0 - di (parameters of all four FMI types for the round trip)
    "BiasCurrent": """
        class BiasCurrent(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.i0 = 1.0
                self.di = 0.25
                self.mode = 1
                self.enabled = True
                self.label = "bias"
                self.i1 = 0.0
                self.i2 = 0.0
                par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
                self.register_variable(Real("i0", **par))
                self.register_variable(Real("di", **par))
                self.register_variable(Integer("mode", **par))
                self.register_variable(Boolean("enabled", **par))
                self.register_variable(String("label", **par))
                self.register_variable(Real("i1", causality=Fmi2Causality.output))
                self.register_variable(Real("i2", causality=Fmi2Causality.output))

            def _update(self):
                s = float(self.mode) if self.enabled else 0.0
                self.i1 = s * (self.i0 + self.di)
                self.i2 = s * (self.i0 - self.di)

            def exit_initialization_mode(self):
                self._update()

            def do_step(self, t, dt):
                self._update()
                return True
    """,
    # F_MX = k (i1 - i2) + c dx,  F_MY = k (i1 + i2) + c dy, computed in do_step
    "AmbActuator": """
        class AmbActuator(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.k = 2.0
                self.c = -0.5
                self.i1 = self.i2 = self.dx = self.dy = 0.0
                self.F_MX = self.F_MY = 0.0
                par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
                self.register_variable(Real("k", **par))
                self.register_variable(Real("c", **par))
                for n in ("i1", "i2", "dx", "dy"):
                    self.register_variable(Real(n, causality=Fmi2Causality.input))
                self.register_variable(Real("F_MX", causality=Fmi2Causality.output))
                self.register_variable(Real("F_MY", causality=Fmi2Causality.output))

            def do_step(self, t, dt):
                self.F_MX = self.k * (self.i1 - self.i2) + self.c * self.dx
                self.F_MY = self.k * (self.i1 + self.i2) + self.c * self.dy
                return True
    """,
    # explicit Euler integrator: d(dx_sp)/dt = g F_MX
    "BearingPedestal": """
        class BearingPedestal(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.g = 1.0
                self.F_MX = self.F_MY = 0.0
                self.dx_sp = self.dy_sp = 0.0
                self.register_variable(Real("g", causality=Fmi2Causality.parameter,
                                            variability=Fmi2Variability.tunable))
                self.register_variable(Real("F_MX", causality=Fmi2Causality.input))
                self.register_variable(Real("F_MY", causality=Fmi2Causality.input))
                self.register_variable(Real("dx_sp", causality=Fmi2Causality.output))
                self.register_variable(Real("dy_sp", causality=Fmi2Causality.output))

            def do_step(self, t, dt):
                self.dx_sp += dt * self.g * self.F_MX
                self.dy_sp += dt * self.g * self.F_MY
                return True
    """,
    # y = level (constant 2.0 by default).  y is a getter so that it is already right in
    # initialization mode, where libcosim propagates initial values (an output only
    # updated in exit_initialization_mode would reach direct-feedthrough FMUs one step late)
    "Source": """
        class Source(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.level = 2.0
                self.register_variable(Real("level", causality=Fmi2Causality.parameter,
                                            variability=Fmi2Variability.tunable))
                self.register_variable(Real("y", causality=Fmi2Causality.output,
                                            getter=lambda: self.level))

            def do_step(self, t, dt):
                return True
    """,
    # y = t at the end of each step
    "Ramp": """
        class Ramp(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.y = 0.0
                self.register_variable(Real("y", causality=Fmi2Causality.output))

            def do_step(self, t, dt):
                self.y = t + dt
                return True
    """,
    # direct feedthrough y = 3 u (evaluated whenever y is read)
    "Gain": """
        class Gain(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.u = 0.0
                self.register_variable(Real("u", causality=Fmi2Causality.input))
                self.register_variable(Real("y", causality=Fmi2Causality.output,
                                            getter=lambda: 3.0 * self.u))

            def do_step(self, t, dt):
                return True
    """,
}

# units to inject into the stand-ins' modelDescription (pythonfmu 0.7.0 cannot declare them):
# name -> BaseUnit attributes, or None for a <Unit> without <BaseUnit>
_UNIT_DEFS = {"A": 'A="1"', "m": 'm="1"', "N": None}
_UNITS = {
    "BiasCurrent": {"i1": "A", "i2": "A", "i0": "A", "di": "A"},
    "AmbActuator": {"i1": "A", "i2": "A", "dx": "m", "dy": "m", "F_MX": "N", "F_MY": "N"},
    "BearingPedestal": {"F_MX": "N", "F_MY": "N", "dx_sp": "m", "dy_sp": "m"},
}


def _inject_units(fmu: Path, units: dict[str, str]) -> None:
    with zipfile.ZipFile(fmu) as zf:
        members = {i.filename: zf.read(i.filename) for i in zf.infolist()}
    root = etree.fromstring(members["modelDescription.xml"])
    used = sorted(set(units.values()))
    ud = etree.Element("UnitDefinitions")
    for u in used:
        ue = etree.SubElement(ud, "Unit", name=u)
        if _UNIT_DEFS[u]:
            k, v = _UNIT_DEFS[u].split("=")
            etree.SubElement(ue, "BaseUnit", {k: v.strip('"')})
    root.find("CoSimulation").addnext(ud)
    for sv in root.iter("ScalarVariable"):
        if sv.get("name") in units:
            sv[0].set("unit", units[sv.get("name")])
    members["modelDescription.xml"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    from pythonfmu import FmuBuilder

    src = tmp_path_factory.mktemp("standin_src")
    out = tmp_path_factory.mktemp("standin_fmus")
    result = {}
    for cls, body in _SCRIPTS.items():
        script = src / f"ambex_ssp_standin_{cls.lower()}_{TAG}.py"
        script.write_text(_HEADER + textwrap.dedent(body))
        fmu = Path(FmuBuilder.build_FMU(script, dest=out))
        assert fmu.name == f"{cls}.fmu"
        if cls in _UNITS:
            _inject_units(fmu, _UNITS[cls])
        result[cls] = fmu
    return result


def _default_system(fmus, experiment=None) -> SystemStructure:
    return SystemStructure(
        name="ambex_default",
        components=[
            Component("BiasCurrent", fmus["BiasCurrent"],
                      {"i0": 1.5, "di": 0.125, "mode": 2, "enabled": True, "label": "x<&>\"y"}),
            Component("AmbActuator", fmus["AmbActuator"], {"k": 4.0, "c": -0.25}),
            Component("BearingPedestal", fmus["BearingPedestal"], {"g": 0.5}),
        ],
        connections=[
            Connection("BiasCurrent", "i1", "AmbActuator", "i1"),
            Connection("BiasCurrent", "i2", "AmbActuator", "i2"),
            Connection("BearingPedestal", "dx_sp", "AmbActuator", "dx"),
            Connection("BearingPedestal", "dy_sp", "AmbActuator", "dy"),
            Connection("AmbActuator", "F_MX", "BearingPedestal", "F_MX"),
            Connection("AmbActuator", "F_MY", "BearingPedestal", "F_MY"),
        ],
        experiment=experiment or DefaultExperiment(0.0, 0.02, 1e-4),
    )


def _sha(p: Path) -> str:
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


def _assert_same(a: SystemStructure, b: SystemStructure, same_fmu_paths: bool = False):
    assert a.name == b.name
    assert [c.name for c in a.components] == [c.name for c in b.components]
    for ca, cb in zip(a.components, b.components):
        assert ca.parameters == cb.parameters
        assert {k: type(v) for k, v in ca.parameters.items()} == \
               {k: type(v) for k, v in cb.parameters.items()}
        assert _sha(ca.fmu_path) == _sha(cb.fmu_path)
        if same_fmu_paths:
            assert Path(ca.fmu_path).resolve() == Path(cb.fmu_path).resolve()
    assert a.connections == b.connections
    assert a.experiment == b.experiment


# ------------------------------------------------------------------ structure
def test_structure_helpers(fmus, tmp_path):
    s = _default_system(fmus)
    assert str(s.connections[0]) == "BiasCurrent.i1 -> AmbActuator.i1"
    assert s.component("AmbActuator").parameters["k"] == 4.0
    with pytest.raises(KeyError, match="Nope"):
        s.component("Nope")
    s2 = s.replace_component("AmbActuator", tmp_path / "Other.fmu")
    assert s2.component("AmbActuator").fmu_path == tmp_path / "Other.fmu"
    assert s.component("AmbActuator").fmu_path == fmus["AmbActuator"]   # original untouched
    s2.component("AmbActuator").parameters["k"] = 1.0
    assert s.component("AmbActuator").parameters["k"] == 4.0
    assert s2.connections == s.connections and s2.experiment == s.experiment
    s.validate_names()
    bad = SystemStructure("bad", s.components, s.connections + [Connection("Ghost", "y", "AmbActuator", "dx")],
                          s.experiment)
    with pytest.raises(ValueError, match=r"Ghost\.y -> AmbActuator\.dx.*'Ghost'"):
        bad.validate_names()


# ------------------------------------------------------------------ round trip
def test_roundtrip_ssp(fmus, tmp_path):
    system = _default_system(fmus)
    path = write_ssp(system, tmp_path / "default.ssp")
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
    assert names == {"SystemStructure.ssd", "resources/BiasCurrent.fmu",
                     "resources/AmbActuator.fmu", "resources/BearingPedestal.fmu"}
    ssp_mod.validate_ssd(ssd)  # SSP 1.0 XSD (fmpy's copy)
    assert ssd.get("version") == "1.0"
    # prefixes matter for libcosim (boost::property_tree matches "ssd:..." literally)
    assert ssd.nsmap["ssd"] == ssp_mod.SSD_NS and ssd.nsmap["ssc"] == ssp_mod.SSC_NS

    ns = ssp_mod.NSMAP
    # connectors with types and units; units declared in ssd:Units from the FMU's UnitDefinitions only
    con = ssd.find(".//ssd:Component[@name='AmbActuator']/ssd:Connectors/ssd:Connector[@name='dx']", ns)
    assert con.get("kind") == "input" and con.find("ssc:Real", ns).get("unit") == "m"
    # "N" is declared without a BaseUnit: SSP cannot name a unit it cannot define, so the FMU's unit
    # applies by SSP's default rule and the connector's description says which it is
    con = ssd.find(".//ssd:Component[@name='AmbActuator']/ssd:Connectors/ssd:Connector[@name='F_MX']", ns)
    assert con.get("kind") == "output" and con.find("ssc:Real", ns).get("unit") is None
    assert "unit N " in con.get("description")
    con = ssd.find(".//ssd:Component[@name='BiasCurrent']/ssd:Connectors/ssd:Connector[@name='mode']", ns)
    assert con.get("kind") == "parameter" and con.find("ssc:Integer", ns) is not None
    units = {u.get("name"): dict(u.find("ssc:BaseUnit", ns).attrib)
             for u in ssd.findall("ssd:Units/ssc:Unit", ns)}
    assert units == {"A": {"A": "1"}, "m": {"m": "1"}}
    # step size in both annotations
    de = ssd.find("ssd:DefaultExperiment", ns)
    assert (de.get("startTime"), de.get("stopTime")) == ("0.0", "0.02")
    assert de.find("ssd:Annotations/ssc:Annotation[@type='com.ambex.master']/ambex:FixedStepMaster",
                   ns).get("stepSize") == "0.0001"
    assert de.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']"
                   "/osp:Algorithm/osp:FixedStepAlgorithm", ns).get("baseStepSize") == "0.0001"

    back = read_system(path, extract_to=tmp_path / "x", validate=True)
    _assert_same(system, back)
    assert all(Path(c.fmu_path).is_relative_to(tmp_path / "x") for c in back.components)
    # default extraction (process cache) gives the same structure
    _assert_same(system, read_system(path))

    # fmpy's own reader accepts the archive (and validates it)
    from fmpy.ssp.ssd import read_ssd
    d = read_ssd(str(path))
    assert [e.name for e in d.system.elements] == [c.name for c in system.components]
    assert len(d.system.connections) == 6
    bc = d.system.elements[0].parameterBindings[0].parameterValues[0]
    assert [(p.name, p.type) for p in bc.parameters] == [
        ("i0", "Real"), ("di", "Real"), ("mode", "Integer"), ("enabled", "Boolean"), ("label", "String")]


def test_roundtrip_experiment_variants(fmus, tmp_path):
    for exp in (DefaultExperiment(), DefaultExperiment(0.5, None, 1 / 3), DefaultExperiment(-1.0, 2.0, None)):
        s = _default_system(fmus, exp)
        back = read_system(write_ssp(s, tmp_path / "v.ssp"), extract_to=tmp_path / f"v{id(exp)}")
        assert back.experiment == exp


def test_ssd_next_to_fmus(fmus, tmp_path):
    system = _default_system(fmus)
    # an .ssd in a sibling folder: sources are relative ("../standin_fmus/X.fmu")
    ssd = write_ssd(system, tmp_path / "cfg" / "mysystem.ssd")
    assert "../" in ssd.read_text()
    _assert_same(system, read_system(ssd), same_fmu_paths=True)
    # SystemStructure.ssd in the FMU folder, read through the folder path
    folder = tmp_path / "flat"
    folder.mkdir()
    for p in fmus.values():
        shutil.copy(p, folder)
    local = system.replace_component("BiasCurrent", folder / "BiasCurrent.fmu") \
                  .replace_component("AmbActuator", folder / "AmbActuator.fmu") \
                  .replace_component("BearingPedestal", folder / "BearingPedestal.fmu")
    write_ssd(local, folder / "SystemStructure.ssd")
    assert 'source="BiasCurrent.fmu"' in (folder / "SystemStructure.ssd").read_text()
    _assert_same(local, read_system(folder), same_fmu_paths=True)


_HAND_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="hand"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="hand">
    <ssd:Elements>
      <ssd:Component name="src" source="{src}">
        <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="params.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="gain" source="{gain}">
        <ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="{se}" startConnector="{sc}" endElement="gain" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>
"""

_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="p" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters><ssv:Parameter name="level"><ssv:Real value="7.5"/></ssv:Parameter></ssv:Parameters>
</ssv:ParameterSet>
"""


def _hand(tmp_path, fmus, **kw) -> Path:
    args = dict(src=fmus["Source"].as_posix(), gain=fmus["Gain"].as_posix(), se="src", sc="y")
    args.update(kw)
    d = tmp_path / uuid.uuid4().hex[:6]
    d.mkdir()
    (d / "params.ssv").write_text(_SSV)
    p = d / "hand.ssd"
    p.write_text(_HAND_SSD.format(**args))
    return p


def test_hand_written_ssd_with_ssv(fmus, tmp_path):
    s = read_system(_hand(tmp_path, fmus), validate=True)
    assert s.component("src").parameters == {"level": 7.5}
    assert s.connections == [Connection("src", "y", "gain", "u")]
    assert s.experiment == DefaultExperiment()


def test_bad_references(fmus, tmp_path):
    with pytest.raises(ValueError, match=r"component 'src': FMU file not found: .*Missing\.fmu"):
        read_system(_hand(tmp_path, fmus, src=(tmp_path / "Missing.fmu").as_posix()))
    with pytest.raises(ValueError, match=r"connection srx\.y -> gain\.u: unknown element 'srx'"):
        read_system(_hand(tmp_path, fmus, se="srx"))
    with pytest.raises(ValueError, match=r"element 'src' has no connector 'yy'"):
        read_system(_hand(tmp_path, fmus, sc="yy"))
    with pytest.raises(ValueError, match=r"SSP/SSD file not found"):
        read_system(tmp_path / "nothing.ssp")
    bad_ssv = _hand(tmp_path, fmus)
    (bad_ssv.parent / "params.ssv").unlink()
    with pytest.raises(ValueError, match=r"component 'src': parameter file not found"):
        read_system(bad_ssv)

    system = _default_system(fmus)
    with pytest.raises(ValueError, match=r"has no variable 'dz_sp', which connection "
                                         r"BearingPedestal\.dz_sp -> AmbActuator\.dx needs"):
        write_ssp(SystemStructure("s", system.components,
                                  [Connection("BearingPedestal", "dz_sp", "AmbActuator", "dx")]),
                  tmp_path / "bad.ssp")
    with pytest.raises(ValueError, match=r"unknown destination component 'AmbActuatr'"):
        write_ssp(SystemStructure("s", system.components,
                                  [Connection("BearingPedestal", "dx_sp", "AmbActuatr", "dx")]),
                  tmp_path / "bad.ssp")
    with pytest.raises(ValueError, match=r"AmbActuator \(AmbActuator.fmu\): has no variable 'kk' to take"):
        write_ssp(SystemStructure("s", [Component("AmbActuator", fmus["AmbActuator"], {"kk": 1.0})], []),
                  tmp_path / "bad.ssp")
    with pytest.raises(ValueError, match=r"parameter 'mode': FMU variable is Integer, got 1.5"):
        write_ssp(SystemStructure("s", [Component("BiasCurrent", fmus["BiasCurrent"], {"mode": 1.5})], []),
                  tmp_path / "bad.ssp")
    with pytest.raises(ValueError, match=r"component 'X': FMU file not found"):
        write_ssp(SystemStructure("s", [Component("X", tmp_path / "X.fmu")], []), tmp_path / "bad.ssp")
    assert not (tmp_path / "bad.ssp").exists()


def test_unit_without_base_unit_is_named_only_in_the_connector_description(fmus, tmp_path):
    """SSP 1.0 needs a BaseUnit for every unit it names, so a unit the FMU defines without one (as K_b's
    N/m1.5, kg m^-1/2 s^-2, must be) is not defined in the SSD: the FMU's unit applies by SSP's default."""
    fmu = tmp_path / "Gain.fmu"
    shutil.copy(fmus["Gain"], fmu)
    _UNIT_DEFS["furlong"] = None
    try:
        _inject_units(fmu, {"u": "furlong"})
    finally:
        del _UNIT_DEFS["furlong"]
    p = write_ssp(SystemStructure("g", [Component("g", fmu)], []), tmp_path / "g.ssp")
    with zipfile.ZipFile(p) as zf:
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
    ns = ssp_mod.NSMAP
    con = ssd.find(".//ssd:Connector[@name='u']", ns)
    assert con.find("ssc:Real", ns).get("unit") is None
    assert con.get("description") == "unit furlong (the FMU gives it no SI base unit)"
    assert ssd.find("ssd:Units", ns) is None


# ------------------------------------------------------------------ libcosim
try:
    import libcosimpy  # noqa: F401
    _HAVE_LIBCOSIM = True
except ImportError:  # optional test dependency
    _HAVE_LIBCOSIM = False
from ambex.hosts import libcosim as cosim_interop  # noqa: E402  (imports libcosimpy lazily)

needs_libcosim = pytest.mark.skipif(not _HAVE_LIBCOSIM, reason="libcosimpy not installed")


@needs_libcosim
def test_libcosim_source_gain(fmus, tmp_path):
    s = SystemStructure("sg", [Component("source", fmus["Source"]), Component("gain", fmus["Gain"]),
                               Component("ramp", fmus["Ramp"]), Component("gain2", fmus["Gain"])],
                        [Connection("source", "y", "gain", "u"), Connection("ramp", "y", "gain2", "u")],
                        DefaultExperiment(0.0, 1.0, 0.1))
    p = write_ssp(s, tmp_path / "sg.ssp")
    r = cosim_interop.run_libcosim(p, 1.0, 0.1, [("source", "y"), ("gain", "y"), ("ramp", "y"), ("gain2", "y")])
    t = np.linspace(0.0, 1.0, 11)
    assert np.allclose(r["time"], t, rtol=0, atol=1e-12)
    assert np.array_equal(r["source.y"], np.full(11, 2.0))
    assert np.array_equal(r["gain.y"], np.full(11, 6.0))      # initial value propagated at t0
    assert np.allclose(r["ramp.y"], t)
    # Jacobi: the gain sees the ramp's output from the previous communication point
    assert np.allclose(r["gain2.y"], 3.0 * np.concatenate([[0.0], t[:-1]]))

    # parameter binding applied by libcosim; .ssd next to FMUs is accepted too
    s2 = SystemStructure("sg2", [Component("source", fmus["Source"], {"level": -1.25}),
                                 Component("gain", fmus["Gain"])],
                         [Connection("source", "y", "gain", "u")], DefaultExperiment(0.0, 0.5, None))
    ssd = write_ssd(s2, tmp_path / "cfg2" / "SystemStructure.ssd")
    r2 = cosim_interop.run_libcosim(ssd, 0.5, 0.25, [("gain", "y")])
    assert np.array_equal(r2["gain.y"], np.full(3, -3.75))
    with pytest.raises(ValueError, match="no variable 'z'"):
        cosim_interop.run_libcosim(ssd, 0.5, 0.25, [("gain", "z")])


def _jacobi_reference(n: int, h: float, p: dict) -> dict[str, np.ndarray]:
    """The stand-in default system stepped by a plain Jacobi master."""
    i1 = p["mode"] * (p["i0"] + p["di"])
    i2 = p["mode"] * (p["i0"] - p["di"])
    F = np.zeros(2)          # actuator outputs (computed in do_step; 0 before the first step)
    d = np.zeros(2)          # pedestal outputs
    Fin = np.zeros(2)        # pedestal inputs
    din = np.zeros(2)        # actuator inputs dx, dy
    out = {"AmbActuator.F_MX": [F[0]], "BearingPedestal.dx_sp": [d[0]], "BearingPedestal.dy_sp": [d[1]]}
    for _ in range(n):
        F_new = np.array([p["k"] * (i1 - i2) + p["c"] * din[0], p["k"] * (i1 + i2) + p["c"] * din[1]])
        d = d + h * p["g"] * Fin
        F = F_new
        Fin, din = F.copy(), d.copy()   # transfer after all steps
        out["AmbActuator.F_MX"].append(F[0])
        out["BearingPedestal.dx_sp"].append(d[0])
        out["BearingPedestal.dy_sp"].append(d[1])
    return {k: np.array(v) for k, v in out.items()}


@needs_libcosim
def test_libcosim_default_system_is_jacobi(fmus, tmp_path):
    system = _default_system(fmus, DefaultExperiment(0.0, 0.01, 1e-3))
    p = write_ssp(system, tmp_path / "default.ssp")
    rec = [("AmbActuator", "F_MX"), ("BearingPedestal", "dx_sp"), ("BearingPedestal", "dy_sp")]
    r = cosim_interop.run_libcosim(p, 0.01, 1e-3, rec)
    params = {**system.component("BiasCurrent").parameters, **system.component("AmbActuator").parameters,
              **system.component("BearingPedestal").parameters}
    ref = _jacobi_reference(10, 1e-3, params)
    assert len(r["time"]) == 11
    for k, v in ref.items():
        np.testing.assert_allclose(r[k], v, rtol=1e-12, atol=1e-15, err_msg=k)
