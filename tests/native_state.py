"""The native build's FMU state bytes, read and written as an attacker who knows the format would.

The format is fmu_src/native/ambex_fmi2.c's (see "FMU state" there); test_hostile_fmu.py and fuzz_worker.py
craft states with it, checksum included, so that what is tested is the check of the values, not the checksum.
"""
from __future__ import annotations

import struct


def fnv1a(data: bytes) -> int:
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


class NativeState:
    """The native build's state bytes: magic "AMBEXST\\0", u32 version, u32 length, char[32] model name,
    u32 n_variables, u32 n_state, f64 time, f64 values by value reference, f64 internal state, u64 FNV-1a
    of everything before (little-endian)."""

    HEADER = struct.Struct("<8sII32sII")

    def __init__(self, blob: bytes, names: list[str]):
        magic, self.version, length, model, n_values, n_state = self.HEADER.unpack_from(blob)
        assert magic == b"AMBEXST\0" and length == len(blob) and n_values == len(names)
        assert struct.unpack_from("<Q", blob, len(blob) - 8)[0] == fnv1a(blob[:-8])
        self.model = model.rstrip(b"\0").decode()
        numbers = struct.unpack_from(f"<{1 + n_values + n_state}d", blob, self.HEADER.size)
        self.time, self.values = numbers[0], dict(zip(names, numbers[1:1 + n_values]))
        self.x = list(numbers[1 + n_values:])
        self.names = names

    def encode(self) -> bytes:
        present = [n for n in self.names if n in self.values]  # a value dropped: another layout
        numbers = [self.time, *(self.values[n] for n in present), *self.x]
        body = self.HEADER.pack(b"AMBEXST\0", self.version, 0, self.model.encode(), len(present), len(self.x))
        body += struct.pack(f"<{len(numbers)}d", *numbers)
        length = len(body) + 8
        body = body[:12] + struct.pack("<I", length) + body[16:]
        return body + struct.pack("<Q", fnv1a(body))

    @classmethod
    def of(cls, blob: bytes, model_description) -> "NativeState":
        """`blob` decoded with the variable names of `model_description` (fmpy's), whose value references
        are the indices of the native variable table."""
        variables = sorted(model_description.modelVariables, key=lambda v: v.valueReference)
        assert [v.valueReference for v in variables] == list(range(len(variables)))
        return cls(blob, [v.name for v in variables])
