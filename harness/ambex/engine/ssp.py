"""SSP 1.0 import/export of :class:`ambex.engine.structure.SystemStructure`.

``write_ssp(system, path)`` writes an ``.ssp`` archive::

    SystemStructure.ssd
    resources/<FMU file>.fmu ...

The SSD uses the SSP 1.0 namespaces with the conventional prefixes
``ssd``/``ssc``/``ssv``.  The prefixes are *not* cosmetic: libcosim parses the
SSD with boost::property_tree, which matches literal ``prefix:name`` tags and
ignores namespaces, so any other prefix makes it fail.

Communication step size: SSP 1.0 has no attribute for it.  It is written twice,
both inside ``ssd:DefaultExperiment/ssd:Annotations``:

* ``ssc:Annotation type="com.ambex.master"`` with ``<ambex:FixedStepMaster
  stepSize="..."/>`` (ours; read back by :func:`read_system`), and
* ``ssc:Annotation type="com.opensimulationplatform"`` with
  ``<osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="..."/></osp:Algorithm>``,
  the form libcosim reads when it is not given an explicit step size.

The fixed-step master and its step are also stated for OMSimulator (3.0), in ``ssd:System/ssd:Annotations``
as ``ssc:Annotation type="org.openmodelica"`` with ``<oms:Annotations><oms:SimulationInformation>
<oms:FixedStepMaster description="oms-ma" stepSize="..." .../>``.  OMSimulator reads it with literal
prefixes and only from the *first* ``ssc:Annotation`` of the System, and refuses a System without it;
its system and component names must match ``[A-Za-z][A-Za-z0-9_]*`` (checked when writing).

Parameter values: every component's ``ssv:ParameterSet`` has the same name, :data:`PARAMETER_SET`:
ecos applies only the sets of the name given at initialization (``ecos simulate --parameterSet default``),
none without one.

Units: a connector's unit is the FMU variable's, defined in ``ssd:Units`` by the FMU's own
``UnitDefinitions``.  A unit the FMU declares without a ``BaseUnit`` (FMI 2.0 allows that; SSP 1.0 needs
one, with integer exponents, for every unit it names) cannot be defined in the SSD: such a connector is
written without a unit, so that SSP's default rule (the FMU variable's unit) applies, and its
``description`` names the unit.

No system-level connectors: connections to them (the SSP way to expose a system's outputs) are refused
by libcosim 0.0.6 (``No such node (<xmlattr>.endElement)``) and by ecos 0.7.2 (``No element named``).

``read_system(path)`` reads an ``.ssp`` archive, a directory containing
``SystemStructure.ssd``, or a ``.ssd`` file whose ``source`` attributes are
relative to the ``.ssd``'s folder.  Parsing is done with lxml by namespace (not
by prefix).  fmpy's ``fmpy.ssp.ssd.read_ssd`` is not used for reading because it
only opens ``.ssp`` archives, does not read ``DefaultExperiment``, connector
types or units, and looks for ``ssd:LinearTransformation`` instead of
``ssc:LinearTransformation``; its bundled SSP 1.0 XSD files are used for
optional schema validation.
"""

from __future__ import annotations

import atexit
import decimal
import hashlib
import math
import os
import re
import shutil
import tempfile
import urllib.parse
import urllib.request
import warnings
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lxml import etree

from .interface import BASE_UNIT_KEYS, FmuInterface, check_fit, parse_bool, read_interface
from .structure import Component, Connection, DefaultExperiment, SystemStructure

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
AMBEX_NS = "urn:com.ambex:ssp-annotations:1.0"
# OMSimulator's namespace is the address of its schema (schema/oms.xsd, targetNamespace).
OMS_NS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"

AMBEX_ANNOTATION = "com.ambex.master"
OSP_ANNOTATION = "com.opensimulationplatform"
OMS_ANNOTATION = "org.openmodelica"
# OMSimulator 3.0's fixed-step master and its default tolerances (unused by a fixed-step master, but
# required attributes of oms:FixedStepMaster in its schema).
OMS_FIXED_STEP_MASTER = "oms-ma"
OMS_TOLERANCE = 1e-4
PARAMETER_SET = "default"
# OMSimulator 3.0's identifier rule (ComRef re_ident) for system and component names.
_OMS_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
FMU_MIME = "application/x-fmu-sharedlibrary"
SSV_MIME = "application/x-ssp-parameter-set"
SSD_NAME = "SystemStructure.ssd"

NSMAP = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS, "ambex": AMBEX_NS, "oms": OMS_NS}

_FMI_TYPES = ("Real", "Integer", "Boolean", "String")
# FMU variable causality -> SSP connector kind (others are not exported)
_KIND = {"input": "input", "output": "output", "parameter": "parameter",
         "calculatedParameter": "calculatedParameter"}



def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


# ================================================================== writing
def _fmt_float(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite value {x!r} cannot be written to SSP")
    return repr(x)


def _typed_value(comp: str, name: str, value: Any, fmi_type: str | None) -> tuple[str, str]:
    """Return (ssv element name, value text), checking value against the FMU type."""
    where = f"component {comp!r} parameter {name!r}"
    if fmi_type is None:  # variable unknown to FMU: take the type from the Python value
        fmi_type = ("Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int)
                    else "Real" if isinstance(value, float) else "String" if isinstance(value, str)
                    else None)
        if fmi_type is None:
            raise ValueError(f"{where}: unsupported value type {type(value).__name__}")
    if fmi_type == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: FMU variable is Real, got {value!r}")
        return "Real", _fmt_float(value)
    if fmi_type in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ValueError(f"{where}: FMU variable is {fmi_type}, got {value!r}")
        return fmi_type, str(int(value))
    if fmi_type == "Boolean":
        if not isinstance(value, bool):
            raise ValueError(f"{where}: FMU variable is Boolean, got {value!r}")
        return "Boolean", "true" if value else "false"
    if fmi_type == "String":
        if not isinstance(value, str):
            raise ValueError(f"{where}: FMU variable is String, got {value!r}")
        return "String", value
    raise ValueError(f"{where}: unsupported FMU type {fmi_type}")


def _resource_names(system: SystemStructure) -> dict[str, str]:
    """component name -> archive member 'resources/<file>.fmu' (deduplicated)."""
    by_file: dict[Path, str] = {}
    used: set[str] = set()
    out: dict[str, str] = {}
    for c in system.components:
        p = Path(c.fmu_path).resolve()
        if p not in by_file:
            stem, suffix = p.stem, p.suffix or ".fmu"
            name, i = f"{stem}{suffix}", 1
            while name.lower() in used:
                i += 1
                name = f"{stem}_{i}{suffix}"
            used.add(name.lower())
            by_file[p] = f"resources/{name}"
        out[c.name] = by_file[p]
    return out


def build_ssd(system: SystemStructure, sources: dict[str, str] | None = None,
              check_fmus: bool = True) -> etree._ElementTree:
    """Build the SSD XML tree for ``system``.

    ``sources`` maps component name to the ``source`` attribute (default
    ``resources/<file>.fmu``).  With ``check_fmus`` every FMU is opened to
    export its interface (connectors with types and units) and to check
    connections and parameters against it.
    """
    system.validate_names()
    _check_identifiers(system)
    sources = sources or _resource_names(system)
    infos: dict[str, FmuInterface] = {}
    for c in system.components:
        if check_fmus or Path(c.fmu_path).is_file():
            if not Path(c.fmu_path).is_file():
                raise ValueError(f"component {c.name!r}: FMU file not found: {c.fmu_path}")
            infos[c.name] = _interface(c)
    # Connections and parameters against the FMU interfaces (of the FMUs at hand, without check_fmus).
    check_fit(SystemStructure(system.name, [c for c in system.components if c.name in infos],
                              [con for con in system.connections if con.src in infos and con.dst in infos]), infos)

    root = etree.Element(_q(SSD_NS, "SystemStructureDescription"), nsmap=NSMAP)
    root.set("version", "1.0")
    root.set("name", system.name)
    root.set("generationTool", "ambex")
    sys_el = etree.SubElement(root, _q(SSD_NS, "System"), name=system.name)
    elements = etree.SubElement(sys_el, _q(SSD_NS, "Elements"))
    units_needed: dict[str, dict[str, float]] = {}

    for c in system.components:
        info = infos.get(c.name)
        comp_el = etree.SubElement(elements, _q(SSD_NS, "Component"), name=c.name,
                                   type=FMU_MIME, source=sources[c.name],
                                   implementation="CoSimulation")
        # connectors: the FMU's interface (or just the connected variables if no FMU)
        connectors: list[tuple[str, str, str, str | None]] = []  # name, kind, type, unit
        if info is not None:
            for v in info.variables.values():
                if v.causality not in _KIND:
                    continue
                if v.type not in _FMI_TYPES:
                    # libcosim panics on ssc:Enumeration connectors; skip them unless used
                    if any((con.src, con.src_var) == (c.name, v.name) or
                           (con.dst, con.dst_var) == (c.name, v.name) for con in system.connections):
                        raise ValueError(f"component {c.name!r}: cannot connect {v.type} "
                                         f"variable {v.name!r}")
                    continue
                connectors.append((v.name, _KIND[v.causality], v.type, v.unit))
        else:
            for con in system.connections:
                if con.src == c.name:
                    connectors.append((con.src_var, "output", "Real", None))
                if con.dst == c.name:
                    connectors.append((con.dst_var, "input", "Real", None))
        if connectors:
            cons_el = etree.SubElement(comp_el, _q(SSD_NS, "Connectors"))
            for name, kind, typ, unit in connectors:
                ce = etree.SubElement(cons_el, _q(SSD_NS, "Connector"), name=name, kind=kind)
                te = etree.SubElement(ce, _q(SSC_NS, typ))
                if typ == "Real" and unit:
                    base = info.units.get(unit)
                    if base is None:
                        ce.set("description", f"unit {unit} (the FMU gives it no SI base unit)")
                        continue
                    prev = units_needed.setdefault(unit, base)
                    if prev != base:
                        warnings.warn(f"SSP export: unit {unit!r} defined differently by "
                                      f"several FMUs; using the first definition")
                    te.set("unit", unit)

        # parameters: one inline ParameterBinding (libcosim only applies the first)
        if c.parameters:
            pb = etree.SubElement(etree.SubElement(comp_el, _q(SSD_NS, "ParameterBindings")),
                                  _q(SSD_NS, "ParameterBinding"))
            pv = etree.SubElement(pb, _q(SSD_NS, "ParameterValues"))
            pset = etree.SubElement(pv, _q(SSV_NS, "ParameterSet"), version="1.0",
                                    name=PARAMETER_SET)
            params = etree.SubElement(pset, _q(SSV_NS, "Parameters"))
            for pname, value in c.parameters.items():
                fmi_type = info.variables[pname].type if info is not None else None  # checked by check_fit
                tag, text = _typed_value(c.name, pname, value, fmi_type)
                p_el = etree.SubElement(params, _q(SSV_NS, "Parameter"), name=pname)
                etree.SubElement(p_el, _q(SSV_NS, tag), value=text)

    if system.connections:
        conns = etree.SubElement(sys_el, _q(SSD_NS, "Connections"))
        for con in system.connections:
            etree.SubElement(conns, _q(SSD_NS, "Connection"), startElement=con.src,
                             startConnector=con.src_var, endElement=con.dst,
                             endConnector=con.dst_var)
    if system.experiment.step_size is not None:
        _add_oms_master(sys_el, system.experiment.step_size)

    if units_needed:
        units_el = etree.SubElement(root, _q(SSD_NS, "Units"))
        for uname, base in units_needed.items():
            u = etree.SubElement(units_el, _q(SSC_NS, "Unit"), name=uname)
            bu = etree.SubElement(u, _q(SSC_NS, "BaseUnit"))
            for k in BASE_UNIT_KEYS:
                if base.get(k):
                    bu.set(k, str(int(base[k])))
            if base.get("factor", 1.0) != 1.0:
                bu.set("factor", _fmt_float(base["factor"]))
            if base.get("offset", 0.0) != 0.0:
                bu.set("offset", _fmt_float(base["offset"]))

    exp = system.experiment
    de = etree.SubElement(root, _q(SSD_NS, "DefaultExperiment"))
    de.set("startTime", _fmt_float(exp.start_time))
    if exp.stop_time is not None:
        de.set("stopTime", _fmt_float(exp.stop_time))
    if exp.step_size is not None:
        if not exp.step_size > 0:
            raise ValueError(f"step size must be > 0, got {exp.step_size!r}")
        anns = etree.SubElement(de, _q(SSD_NS, "Annotations"))
        a = etree.SubElement(anns, _q(SSC_NS, "Annotation"), type=AMBEX_ANNOTATION)
        etree.SubElement(a, _q(AMBEX_NS, "FixedStepMaster"), stepSize=_fmt_float(exp.step_size))
        a = etree.SubElement(anns, _q(SSC_NS, "Annotation"), type=OSP_ANNOTATION)
        alg = etree.SubElement(a, _q(OSP_NS, "Algorithm"))
        etree.SubElement(alg, _q(OSP_NS, "FixedStepAlgorithm"),
                         baseStepSize=_fmt_float(exp.step_size))
    return etree.ElementTree(root)


def _add_oms_master(sys_el: etree._Element, step_size: float) -> None:
    """OMSimulator's fixed-step master with the system's step (see the module docstring)."""
    anns = etree.SubElement(sys_el, _q(SSD_NS, "Annotations"))
    a = etree.SubElement(anns, _q(SSC_NS, "Annotation"), type=OMS_ANNOTATION)
    info = etree.SubElement(etree.SubElement(a, _q(OMS_NS, "Annotations")), _q(OMS_NS, "SimulationInformation"))
    etree.SubElement(info, _q(OMS_NS, "FixedStepMaster"), description=OMS_FIXED_STEP_MASTER,
                     stepSize=_fmt_decimal(step_size), absoluteTolerance=_fmt_decimal(OMS_TOLERANCE),
                     relativeTolerance=_fmt_decimal(OMS_TOLERANCE))


def _fmt_decimal(x: float) -> str:
    """The shortest exact text of `x` without an exponent (OMSimulator's schema types them xs:decimal)."""
    return format(decimal.Decimal(_fmt_float(x)), "f")


def _check_identifiers(system: SystemStructure) -> None:
    for what, name in [("system", system.name)] + [("component", c.name) for c in system.components]:
        if not _OMS_IDENT.fullmatch(name):
            raise ValueError(f"{what} name {name!r} is not an identifier ([A-Za-z][A-Za-z0-9_]*, which "
                             "OMSimulator requires of SSP system and component names)")


def _ssd_bytes(tree: etree._ElementTree) -> bytes:
    return etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def write_ssp(system: SystemStructure, path: Path | str, *, validate: bool = True) -> Path:
    """Write ``system`` as an SSP 1.0 archive (SSD + FMUs under ``resources/``)."""
    path = Path(path)
    sources = _resource_names(system)
    tree = build_ssd(system, sources, check_fmus=True)
    if validate:
        validate_ssd(tree)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    with zipfile.ZipFile(tmp, "w") as zf:
        zf.writestr(zipfile.ZipInfo(SSD_NAME, date_time=(2000, 1, 1, 0, 0, 0)),
                    _ssd_bytes(tree), compress_type=zipfile.ZIP_DEFLATED)
        written: set[str] = set()
        for c in system.components:
            member = sources[c.name]
            if member not in written:
                zf.write(c.fmu_path, member, compress_type=zipfile.ZIP_STORED)
                written.add(member)
    os.replace(tmp, path)
    return path


def write_ssd(system: SystemStructure, path: Path | str, *, relative_to: Path | None = None,
              validate: bool = True) -> Path:
    """Write only ``SystemStructure.ssd`` (FMUs stay where they are); ``source``
    attributes are paths relative to the SSD's folder."""
    path = Path(path)
    base = Path(relative_to or path.parent).resolve()
    sources = {c.name: Path(os.path.relpath(Path(c.fmu_path).resolve(), base)).as_posix()
               for c in system.components}
    tree = build_ssd(system, sources, check_fmus=True)
    if validate:
        validate_ssd(tree)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(_ssd_bytes(tree))
    return path


def validate_ssd(tree: etree._ElementTree | etree._Element) -> None:
    """Validate against the SSP 1.0 XSD shipped with fmpy (ValueError on failure)."""
    schema = _schema("SystemStructureDescription.xsd")
    if schema is None:
        return
    root = tree.getroot() if hasattr(tree, "getroot") else tree
    if not schema.validate(root):
        msgs = "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log)
        raise ValueError(f"SSD does not validate against SSP 1.0 schema: {msgs}")


_SCHEMAS: dict[str, Any] = {}


def _schema(name: str):
    if name not in _SCHEMAS:
        try:
            import fmpy.ssp.ssd as fssd
            p = Path(fssd.__file__).parent / "schema" / name
            _SCHEMAS[name] = etree.XMLSchema(file=str(p)) if p.is_file() else None
        except Exception:  # pragma: no cover - fmpy missing or schema broken
            _SCHEMAS[name] = None
    return _SCHEMAS[name]


# ================================================================== reading
_CACHE_ROOT: Path | None = None


def _cache_root() -> Path:
    global _CACHE_ROOT
    if _CACHE_ROOT is None:
        _CACHE_ROOT = Path(tempfile.mkdtemp(prefix="ambex-ssp-"))
        atexit.register(shutil.rmtree, _CACHE_ROOT, True)
    return _CACHE_ROOT


def extract_ssp(ssp_path: Path | str, dest: Path | str | None = None) -> Path:
    """Extract an .ssp archive; returns the folder holding SystemStructure.ssd.

    Without ``dest`` the archive goes to a per-process cache folder (removed at
    exit); the same archive content is extracted once per process.
    """
    ssp_path = Path(ssp_path)
    if not zipfile.is_zipfile(ssp_path):
        raise ValueError(f"{ssp_path} is not an SSP (zip) archive")
    if dest is None:
        h = hashlib.sha1()
        with open(ssp_path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        dest = _cache_root() / f"{ssp_path.stem}-{h.hexdigest()[:16]}"
        if (dest / SSD_NAME).is_file():
            return dest
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    root = dest.resolve()
    try:
        with zipfile.ZipFile(ssp_path) as zf:
            for m in zf.infolist():
                target = (root / m.filename).resolve()
                if root != target and root not in target.parents:
                    raise ValueError(f"{ssp_path}: archive member {m.filename!r} escapes the archive")
            zf.extractall(root)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, NotImplementedError) as exc:
        # e.g. "Bad CRC-32": a damaged archive; leave no half-extracted copy for the next read to trust
        (root / SSD_NAME).unlink(missing_ok=True)
        raise ValueError(f"{ssp_path}: damaged SSP archive: {exc}") from None
    if not (root / SSD_NAME).is_file():
        raise ValueError(f"{ssp_path}: archive has no {SSD_NAME}")
    return root


def _source_path(base: Path, source: str) -> Path:
    if source.startswith("file:"):
        return Path(urllib.request.url2pathname(urllib.parse.urlparse(source).path))
    if "://" in source:
        raise ValueError(f"unsupported source URI {source!r}")
    return (base / urllib.parse.unquote(source)).resolve()


def _read_parameter_set(pset: etree._Element, where: str, prefix: str = "") -> dict[str, Any]:
    if pset.tag != _q(SSV_NS, "ParameterSet"):
        raise ValueError(f"{where}: expected ssv:ParameterSet, found {pset.tag}")
    out: dict[str, Any] = {}
    for p in pset.findall("ssv:Parameters/ssv:Parameter", NSMAP):
        name = p.get("name")
        if not name:
            raise ValueError(f"{where}: ssv:Parameter without name")
        pw = f"{where} parameter {name!r}"
        vals = [e for e in p if isinstance(e.tag, str) and e.tag.startswith(f"{{{SSV_NS}}}")]
        if not vals:
            raise ValueError(f"{pw}: no value element")
        e = vals[0]
        kind = etree.QName(e).localname
        text = e.get("value")
        if text is None:
            raise ValueError(f"{pw}: missing value attribute")
        if kind == "Real":
            value: Any = float(text)
        elif kind in ("Integer", "Enumeration"):
            value = int(text)
        elif kind == "Boolean":
            value = parse_bool(text, pw)
        elif kind == "String":
            value = text
        else:
            raise ValueError(f"{pw}: unsupported parameter type {kind}")
        out[prefix + name] = value
    return out


def read_system(path: Path | str, extract_to: Path | str | None = None, *,
                check_fmus: bool = True, validate: bool = False) -> SystemStructure:
    """Read an ``.ssp`` archive, an ``.ssd`` file or a folder with ``SystemStructure.ssd``.

    FMU paths in the result are absolute.  With ``check_fmus`` every connection
    is checked against the FMU's modelDescription as well as against the
    declared connectors.  ``validate`` additionally checks the SSD against the
    SSP 1.0 schema.
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"SSP/SSD file not found: {path}")
    if path.is_dir():
        ssd_path = path / SSD_NAME
    elif path.suffix.lower() == ".ssd":
        ssd_path = path
    else:
        ssd_path = extract_ssp(path, extract_to) / SSD_NAME
    if not ssd_path.is_file():
        raise ValueError(f"no {SSD_NAME} in {path}")
    base = ssd_path.parent.resolve()
    try:
        tree = etree.parse(str(ssd_path))
    except etree.XMLSyntaxError as e:
        raise ValueError(f"{ssd_path}: invalid XML: {e}") from e
    if validate:
        validate_ssd(tree)
    root = tree.getroot()
    if root.tag != _q(SSD_NS, "SystemStructureDescription"):
        raise ValueError(f"{ssd_path}: root element is {root.tag}, expected "
                         f"ssd:SystemStructureDescription ({SSD_NS})")
    sys_el = root.find("ssd:System", NSMAP)
    if sys_el is None:
        raise ValueError(f"{ssd_path}: no ssd:System element")
    name = sys_el.get("name") or root.get("name") or ssd_path.stem

    components: list[Component] = []
    connectors: dict[str, dict[str, str]] = {}   # comp -> connector name -> kind
    elements = sys_el.find("ssd:Elements", NSMAP)
    for el in (elements if elements is not None else []):
        if not isinstance(el.tag, str):
            continue  # comments
        local = etree.QName(el).localname
        if el.tag != _q(SSD_NS, "Component"):
            raise ValueError(f"{ssd_path}: unsupported element ssd:{local} "
                             f"{el.get('name')!r} (only flat systems of FMU components)")
        cname = el.get("name")
        if not cname:
            raise ValueError(f"{ssd_path}: ssd:Component without name")
        ctype = el.get("type", FMU_MIME)
        if ctype != FMU_MIME:
            raise ValueError(f"component {cname!r}: unsupported type {ctype!r}")
        source = el.get("source")
        if not source:
            raise ValueError(f"component {cname!r}: no source attribute")
        fmu = _source_path(base, source)
        if not fmu.is_file():
            raise ValueError(f"component {cname!r}: FMU file not found: {fmu} (source={source!r})")
        cons = {}
        for ce in el.findall("ssd:Connectors/ssd:Connector", NSMAP):
            cons[ce.get("name")] = ce.get("kind")
        connectors[cname] = cons

        params: dict[str, Any] = {}
        for pb in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NSMAP):
            where = f"component {cname!r}"
            ptype = pb.get("type", SSV_MIME)
            if ptype != SSV_MIME:
                raise ValueError(f"{where}: unsupported parameter binding type {ptype!r}")
            if pb.find("ssd:ParameterMapping", NSMAP) is not None:
                raise ValueError(f"{where}: ssd:ParameterMapping is not supported")
            prefix = pb.get("prefix", "")
            psrc = pb.get("source")
            if psrc:
                ssv = _source_path(base, psrc).resolve()
                if base not in ssv.parents:
                    # A system file names its own parameter files; one elsewhere (../../etc/passwd) is not read.
                    raise ValueError(f"{where}: parameter file {psrc!r} is outside the system's folder {base}; "
                                     "refused")
                if not ssv.is_file():
                    raise ValueError(f"{where}: parameter file not found: {ssv} (source={psrc!r})")
                try:
                    ssv_root = etree.parse(str(ssv)).getroot()
                except etree.XMLSyntaxError as e:
                    raise ValueError(f"{where}: parameter file {psrc!r}: invalid XML: {e}") from None
                params.update(_read_parameter_set(ssv_root, f"{where} ({psrc})", prefix))
            pv = pb.find("ssd:ParameterValues", NSMAP)
            if pv is not None:
                for pset in pv:
                    if isinstance(pset.tag, str):
                        params.update(_read_parameter_set(pset, where, prefix))
        components.append(Component(cname, fmu, params))

    names = {c.name for c in components}
    connections: list[Connection] = []
    for ce in sys_el.findall("ssd:Connections/ssd:Connection", NSMAP):
        a = {k: ce.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector")}
        desc = (f"{a['startElement']}.{a['startConnector']} -> "
                f"{a['endElement']}.{a['endConnector']}")
        if a["startElement"] is None or a["endElement"] is None:
            raise ValueError(f"connection {desc}: connections to system connectors are not supported")
        for role in ("start", "end"):
            el_name, con_name = a[f"{role}Element"], a[f"{role}Connector"]
            if el_name not in names:
                raise ValueError(f"connection {desc}: unknown element {el_name!r} "
                                 f"(elements: {', '.join(sorted(names))})")
            if not con_name:
                raise ValueError(f"connection {desc}: missing {role}Connector")
            if connectors[el_name] and con_name not in connectors[el_name]:
                raise ValueError(f"connection {desc}: element {el_name!r} has no connector "
                                 f"{con_name!r}")
        for t in ce:
            if isinstance(t.tag, str) and etree.QName(t).localname.endswith("Transformation"):
                raise ValueError(f"connection {desc}: {etree.QName(t).localname} is not supported")
        connections.append(Connection(a["startElement"], a["startConnector"],
                                      a["endElement"], a["endConnector"]))

    experiment = _read_experiment(root.find("ssd:DefaultExperiment", NSMAP))
    system = SystemStructure(name, components, connections, experiment)
    system.validate_names()
    if check_fmus:
        _check_against_fmus(system)
    return system


def _read_experiment(de: etree._Element | None) -> DefaultExperiment:
    if de is None:
        return DefaultExperiment()

    def number(text: str, what: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"SSD DefaultExperiment: {what} = {text!r} is not a number") from None

    start = number(de.get("startTime", "0.0"), "startTime")
    stop = de.get("stopTime")
    step: float | None = None
    osp_step: float | None = None
    # SSP 1.0 puts them in ssd:Annotations; ssc:Annotations is accepted as well
    for ann in (de.findall("ssd:Annotations/ssc:Annotation", NSMAP)
                + de.findall("ssc:Annotations/ssc:Annotation", NSMAP)):
        typ = ann.get("type")
        if typ == AMBEX_ANNOTATION:
            if ann.get("stepSize") is not None:       # lenient: attribute on the annotation
                step = number(ann.get("stepSize"), "stepSize")
            for child in ann:
                if isinstance(child.tag, str) and child.get("stepSize") is not None:
                    step = number(child.get("stepSize"), "stepSize")
        elif typ == OSP_ANNOTATION:
            fs = ann.find("osp:Algorithm/osp:FixedStepAlgorithm", NSMAP)
            if fs is not None and fs.get("baseStepSize") is not None:
                osp_step = number(fs.get("baseStepSize"), "baseStepSize")
    return DefaultExperiment(start, number(stop, "stopTime") if stop is not None else None,
                             step if step is not None else osp_step)


def _interface(c: Component) -> FmuInterface:
    try:
        return read_interface(c.fmu_path)
    except ValueError as e:
        raise ValueError(f"component {c.name!r}: cannot read FMU {c.fmu_path}: {e}") from None


def _check_against_fmus(system: SystemStructure) -> None:
    """The system read from an SSD against its FMUs, by the same rules as before a run (check_fit)."""
    check_fit(system, {c.name: _interface(c) for c in system.components})
