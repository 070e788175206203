"""What the Python running an FMU must have, read from the FMU's resources/requirements.txt.

The FMU build writes that file (pythonfmu's convention; ``pythonfmu deploy`` installs from it). A line
ending in ``# recommended: <why>`` names a package the FMU runs without, more slowly. Checked when the
kit is imported, before anything needs numpy: a missing requirement is an ImportError that says what to
install, which the importer sees as the reason fmi2Instantiate failed.
"""
from __future__ import annotations

import importlib.util
import re
import sys
from dataclasses import dataclass
from pathlib import Path

# In an FMU the kit lives in resources/<kit>/, next to requirements.txt and pythonfmu's slavemodule.txt;
# installed or in a source tree, its folder is no FMU's and states nothing.
RESOURCES = Path(__file__).resolve().parents[1]
REQUIREMENTS_FILE = RESOURCES / "requirements.txt"
IN_AN_FMU = (RESOURCES / "slavemodule.txt").is_file()


@dataclass(frozen=True)
class Requirement:
    spec: str  # "numpy>=1.26"
    module: str  # "numpy"
    why: str | None = None  # set for a recommended package: what is lost without it

    @property
    def recommended(self) -> bool:
        return self.why is not None


def read_requirements(path: Path = REQUIREMENTS_FILE) -> list[Requirement]:
    try:
        text = path.read_text()
    except OSError:
        return []
    found = []
    for line in text.splitlines():
        spec, _, comment = line.partition("#")
        spec = spec.strip()
        if not spec:
            continue
        module = re.split(r"[<>=!~;\[ ]", spec, maxsplit=1)[0].replace("-", "_").lower()
        why = comment.split("recommended:", 1)[1].strip() if "recommended:" in comment else None
        found.append(Requirement(spec, module, why))
    return found


# Those of the FMU that imported this package first (FMUs of one build share it); an instance reads its
# own FMU's file (AmbexSlave), since test FMUs of the same build may state none.
REQUIREMENTS = read_requirements() if IN_AN_FMU else []


def importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def this_python() -> str:
    return f"Python {sys.version.split()[0]} at {sys.prefix}"


def check_required() -> None:
    """Raise ImportError naming what to install (or set) if a required package cannot be imported."""
    missing = [r.spec for r in REQUIREMENTS if not r.recommended and not importable(r.module)]
    if missing:
        raise ImportError(
            f"this FMU needs {', '.join(missing)} in the Python that runs it ({this_python()}), which cannot "
            f"import it. Install it there (python -m pip install {' '.join(repr(m) for m in missing)}), or set "
            "PYTHONPATH to the site-packages folder of an environment that has it (in a host that is not "
            "Python, AMBEX_LIBPYTHON chooses the Python; see the FMU's resources/requirements.txt)")


def missing_recommended(requirements: list[Requirement]) -> list[str]:
    """A warning text for each recommended package that cannot be imported."""
    return [f"{r.spec} is not installed in the Python running this FMU ({this_python()}): {r.why}. Install it "
            f"there (python -m pip install {r.spec!r})" for r in requirements
            if r.recommended and not importable(r.module)]


def description_line(requirements: list[Requirement]) -> str:
    """One sentence for the modelDescription: what the FMU needs to run."""
    required = [r.spec for r in requirements if not r.recommended]
    recommended = [f"{r.spec} recommended ({r.why})" for r in requirements if r.recommended]
    if not requirements:
        return ""
    return (f"Runs Python code (pythonfmu): needs Python 3 with {', '.join(required) or 'no other packages'}"
            + (f"; {'; '.join(recommended)}" if recommended else "") + " (resources/requirements.txt).")
