"""Conversion between two units an FMU's UnitDefinitions declare (FMI 2.0 BaseUnit: SI exponents, factor, offset).

A value v in unit u is factor_u * v + offset_u in SI base units. Two units convert by a scale alone when
they have the same exponents and no offset: v_b = (factor_a / factor_b) v_a.
"""
from __future__ import annotations

BASE_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def same_dimension(a: dict | None, b: dict | None) -> bool:
    """Whether two base-unit definitions ({exponent keys..., "factor", "offset"}) have the same SI exponents."""
    if a is None or b is None:
        return False
    return all(int(a.get(k, 0)) == int(b.get(k, 0)) for k in BASE_UNIT_KEYS)


def scale_between(a: dict | None, b: dict | None) -> float | None:
    """The factor k with value_in_b = k * value_in_a, or None if the units differ by more than a scale (other
    exponents, an offset, or a unit without definition)."""
    if not same_dimension(a, b) or a.get("offset", 0.0) or b.get("offset", 0.0):
        return None
    return float(a.get("factor", 1.0)) / float(b.get("factor", 1.0))
