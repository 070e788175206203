"""Designs of a parameter study: what values each varied parameter takes, and which combinations are cases.

Knows nothing about FMUs or bearings: a design maps parameter names ("Component.variable") to values.

SPEC syntax (one per varied parameter):

    0,0.5,1            a list of values (a single value is a list of one)
    0:2:9              9 values evenly spaced from 0 to 2, both included
    0:2                the interval [0, 2]: uniform in a random or Latin-hypercube design
    uniform(0,2)       the same, written out
    loguniform(1e-4,1e-3)   log-uniform on [1e-4, 1e-3]
    normal(1800,50)    normal with mean 1800 and standard deviation 50

A full-factorial design ("grid", the default) takes every combination of lists and counted ranges; a
"random" or "lhs" design (scipy.stats.qmc.LatinHypercube) draws `samples` cases with a seed, each
parameter through its distribution's quantile function (a list is drawn from uniformly).
"""
from __future__ import annotations

import csv
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DESIGNS = ("grid", "random", "lhs")


class DesignError(ValueError):
    """A SPEC, a design or a case file that cannot be used; the message says which and why."""


@dataclass(frozen=True)
class Spec:
    """The values of one varied parameter: a finite list, or a distribution (`kind`, `args`)."""

    name: str
    text: str
    values: tuple | None = None     # a list, or a counted range expanded
    kind: str | None = None         # "uniform", "loguniform", "normal" for distributions
    args: tuple[float, ...] = ()

    @property
    def is_list(self) -> bool:
        return self.values is not None

    def quantile(self, u: np.ndarray) -> list:
        """Values at probabilities `u` in [0, 1) (the inverse CDF; a list: its elements in equal shares)."""
        u = np.asarray(u, dtype=float)
        if self.is_list:
            idx = np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)
            return [self.values[i] for i in idx]
        if self.kind == "uniform":
            lo, hi = self.args
            return [float(v) for v in lo + u * (hi - lo)]
        if self.kind == "loguniform":
            lo, hi = self.args
            return [float(v) for v in np.exp(np.log(lo) + u * (np.log(hi) - np.log(lo)))]
        from scipy.stats import norm
        mean, std = self.args
        return [float(v) for v in norm.ppf(u, loc=mean, scale=std)]


_DIST = re.compile(r"^\s*(uniform|loguniform|normal)\s*\((.*)\)\s*$", re.IGNORECASE)


def _number(name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DesignError(f"{name}: {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise DesignError(f"{name}: {text.strip()!r} is not a finite number")
    return value


def parse_spec(name: str, text: str) -> Spec:
    """Parse one SPEC (see the module docstring). List elements stay strings: the variable's type types them.

    Raises DesignError for an empty list, a range that is empty or reversed, a count below 2, non-numeric
    bounds or a distribution with bad arguments.
    """
    text = text.strip()
    if not text:
        raise DesignError(f"{name}: no values given")
    m = _DIST.match(text)
    if m:
        kind = m.group(1).lower()
        args = [a for a in m.group(2).split(",")]
        if len(args) != 2:
            raise DesignError(f"{name}: {kind}() takes two numbers, got {text!r}")
        a, b = (_number(name, x) for x in args)
        if kind in ("uniform", "loguniform") and not b > a:
            raise DesignError(f"{name}: {text!r} is an empty or reversed interval (need low < high)")
        if kind == "loguniform" and not a > 0:
            raise DesignError(f"{name}: {text!r}: loguniform needs low > 0")
        if kind == "normal" and not b > 0:
            raise DesignError(f"{name}: {text!r}: the standard deviation must be > 0")
        return Spec(name, text, kind=kind, args=(a, b))
    if ":" in text:
        parts = text.split(":")
        if len(parts) not in (2, 3):
            raise DesignError(f"{name}: {text!r}: a range is START:STOP:COUNT (or START:STOP for an interval)")
        lo, hi = _number(name, parts[0]), _number(name, parts[1])
        if not hi > lo:
            raise DesignError(f"{name}: {text!r} is an empty or reversed range (need START < STOP)")
        if len(parts) == 2:
            return Spec(name, text, kind="uniform", args=(lo, hi))
        try:
            count = int(parts[2])
        except ValueError:
            raise DesignError(f"{name}: {text!r}: the count {parts[2].strip()!r} is not a whole number") from None
        if count < 2:
            raise DesignError(f"{name}: {text!r}: a range needs a count of at least 2")
        return Spec(name, text, values=tuple(float(v) for v in np.linspace(lo, hi, count)))
    values = tuple(v.strip() for v in text.split(","))
    if any(not v for v in values):
        raise DesignError(f"{name}: {text!r} has an empty element")
    return Spec(name, text, values=values)


def parse_vary(items: list[str]) -> list[Spec]:
    """Parse --vary COMP.VAR=SPEC items; a parameter may be varied once."""
    specs: list[Spec] = []
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise DesignError(f"--vary {item!r}: expected COMP.VAR=SPEC")
        if "." not in name:
            raise DesignError(f"--vary {item!r}: {name!r} is not Component.variable")
        if any(s.name == name for s in specs):
            raise DesignError(f"--vary: {name} is varied twice")
        specs.append(parse_spec(name, text))
    return specs


@dataclass(frozen=True)
class Design:
    """How cases are made from the specs: `kind` in DESIGNS; `samples` and `seed` for random and lhs."""

    specs: tuple[Spec, ...]
    kind: str = "grid"
    samples: int | None = None
    seed: int | None = None

    def __post_init__(self):
        if self.kind not in DESIGNS:
            raise DesignError(f"design {self.kind!r}: choose one of {', '.join(DESIGNS)}")
        if not self.specs:
            raise DesignError("nothing to vary: give at least one --vary COMP.VAR=SPEC (or --cases FILE.csv)")
        if self.kind == "grid":
            continuous = [s.name for s in self.specs if not s.is_list]
            if continuous:
                raise DesignError(f"{', '.join(continuous)}: a distribution or interval has no grid; give "
                                  "START:STOP:COUNT or a list, or use --design lhs/random with --samples N")
            if self.samples is not None:
                raise DesignError("--samples is for --design lhs or random; a grid has one case per combination")
        else:
            if self.samples is None or self.samples < 1:
                raise DesignError(f"--design {self.kind} needs --samples N (N >= 1)")

    def describe(self) -> dict:
        return {"kind": self.kind, "vary": {s.name: s.text for s in self.specs}, "samples": self.samples,
                "seed": self.seed}

    def cases(self) -> list[dict]:
        """The cases as {name: value} in a fixed order (values as parsed: strings from lists, floats otherwise)."""
        names = [s.name for s in self.specs]
        if self.kind == "grid":
            return [dict(zip(names, combo)) for combo in itertools.product(*(s.values for s in self.specs))]
        d = len(self.specs)
        if self.kind == "lhs":
            from scipy.stats import qmc
            u = qmc.LatinHypercube(d=d, seed=self.seed).random(self.samples)
        else:
            u = np.random.default_rng(self.seed).random((self.samples, d))
        columns = [s.quantile(u[:, j]) for j, s in enumerate(self.specs)]
        return [dict(zip(names, row)) for row in zip(*columns)]


@dataclass(frozen=True)
class CaseFile:
    """Cases read from a CSV file: a header of Component.variable names, one case per row."""

    path: Path
    names: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    sha256: str

    def describe(self) -> dict:
        return {"kind": "csv", "file": str(self.path), "sha256": self.sha256, "vary": list(self.names)}

    def cases(self) -> list[dict]:
        return [dict(zip(self.names, row)) for row in self.rows]


def read_case_file(path: Path | str) -> CaseFile:
    import hashlib

    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DesignError(f"--cases {path}: {exc.strerror or exc}") from None
    lines = [row for row in csv.reader(raw.decode("utf-8-sig").splitlines()) if any(c.strip() for c in row)]
    if len(lines) < 2:
        raise DesignError(f"--cases {path}: needs a header of Component.variable names and at least one row")
    names = tuple(c.strip() for c in lines[0])
    bad = [n for n in names if "." not in n]
    if bad:
        raise DesignError(f"--cases {path}: header {', '.join(map(repr, bad))} is not Component.variable")
    if len(set(names)) != len(names):
        raise DesignError(f"--cases {path}: a column appears twice in the header")
    rows = []
    for k, row in enumerate(lines[1:], start=2):
        if len(row) != len(names):
            raise DesignError(f"--cases {path}: line {k} has {len(row)} values for {len(names)} columns")
        if any(not c.strip() for c in row):
            raise DesignError(f"--cases {path}: line {k} has an empty value")
        rows.append(tuple(c.strip() for c in row))
    return CaseFile(path.resolve(), names, tuple(rows), hashlib.sha256(raw).hexdigest())
