"""Each concept has its home, and the homes depend on each other in one direction only.

The engine (ambex.engine) is generic co-simulation: it must not import the bearing application, the physics
or the signal analysis. The signal analysis (ambex.diagnosis) works on arrays: it must not import FMI
libraries or the engine.
"""
from __future__ import annotations

import ast
from pathlib import Path

import ambex

HARNESS = Path(ambex.__file__).parent


def _imports(path: Path) -> set[str]:
    """Absolute module names imported by `path` (relative imports resolved against its package)."""
    tree = ast.parse(path.read_text(), str(path))
    package = ".".join(("ambex",) + path.relative_to(HARNESS).parent.parts)
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def _violations(folder: Path, forbidden: tuple[str, ...]) -> list[str]:
    out = []
    for path in sorted(folder.rglob("*.py")):
        for name in sorted(_imports(path)):
            if any(name == f or name.startswith(f + ".") for f in forbidden):
                out.append(f"{path.relative_to(HARNESS)} imports {name}")
    return out


def test_the_engine_imports_nothing_about_bearings():
    forbidden = ("ambex.bearing", "ambex.diagnosis", "ambex.hosts", "ambex_model", "ambex_fmukit")
    # The package itself (ambex/__init__) is the application's facade: importing it from the engine would
    # pull the application in, so only its submodules may be named.
    assert _violations(HARNESS / "engine", forbidden) == []
    for path in (HARNESS / "engine").rglob("*.py"):
        assert "ambex" not in {n for n in _imports(path) if "." not in n}, f"{path} imports the ambex facade"


def test_the_signal_analysis_knows_neither_fmi_nor_the_engine():
    # The bearing kinematics are shared with the FMUs: ambex_model.kinematics (a pure module) is the one
    # implementation, so the analysis may import it, and nothing else of the FMU side.
    allowed = ("ambex_model.kinematics",)
    forbidden = ("ambex.engine", "ambex.bearing", "fmpy", "pythonfmu", "ambex_model", "ambex_fmukit")
    names = _imports(HARNESS / "diagnosis.py")
    names = {n for n in names if not any(n == a or n.startswith(a + ".") for a in allowed)}
    assert not [n for n in names if any(n == f or n.startswith(f + ".") for f in forbidden)]
    assert "ambex_model.kinematics" in _imports(HARNESS / "diagnosis.py")


def test_a_rule_violation_would_be_seen(tmp_path):
    # The checker itself: a relative import of the application from inside the engine is caught.
    fake = HARNESS / "engine" / "_layout_probe_tmp.py"
    fake.write_text("from ..bearing import systems\n")
    try:
        assert _violations(HARNESS / "engine", ("ambex.bearing",)) == [
            "engine/_layout_probe_tmp.py imports ambex.bearing",
            "engine/_layout_probe_tmp.py imports ambex.bearing.systems"]
    finally:
        fake.unlink()
