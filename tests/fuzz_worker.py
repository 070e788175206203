"""Runs FMI call programs on one FMU through fmpy, in a process of its own, for test_fuzz_fmus.py.

    python fuzz_worker.py FMU_PATH

reads one program per line on stdin (JSON: a list of operations) and answers one line per program (JSON:
a list of results, one per operation). A crash of the FMU ends this process, which the test sees. Every
program gets a fresh instance. Operations:

    ["setup", t0]  ["enter"]  ["exit"]  ["terminate"]  ["step", dt_or_null, h]  (null: at the FMU's time)
    ["set", name, value]  ["get"]  ["save"]  ["restore", k]  ["restore_edited", k, edit]

`edit` changes the k-th saved state's serialized JSON: ["drop", key], ["put", key, value] or
["array", key, list]; for the native build the same edits in its byte format
(see `edited_native`). A result is {"status": s} (0 OK ... 4 Fatal), with "values" for get and, for a set
or restore that was refused, "changed": whether the outputs differ from before the call.
"""
import json
import struct
import sys
from ctypes import byref, c_void_p

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from ambex.engine.fmi import unpacked
from native_state import NativeState

NATIVE_MAGIC = b"AMBEXST\0"

WORST = [0]


def _log(env, name, status, category, message):
    WORST[0] = max(WORST[0], int(status))


LOGGER = fmi2CallbackLoggerTYPE(_log)


def callbacks():
    cb = fmi2CallbackFunctions()
    cb.logger = LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    cb.componentEnvironment = c_void_p(1)
    from fmpy.logging import addLoggerProxy
    addLoggerProxy(byref(cb))
    return cb


def call(f, *args):
    WORST[0] = 0
    try:
        value = f(*args)
        status = 0
    except FMICallException as exc:
        value, status = None, exc.status
    return max(status, WORST[0]), value


def edited(md, blob: bytes, edit) -> bytes:
    """The serialized state `blob` with `edit` applied, in the build's own format (JSON or native bytes)."""
    if blob.startswith(NATIVE_MAGIC):
        return edited_native(NativeState.of(blob, md), blob, edit)
    doc = json.loads(blob.decode())
    values = doc["values"]
    if edit[0] == "drop":
        values.pop(edit[1], None)
    elif edit[0] == "put":
        values[edit[1]] = edit[2]
    else:
        values[edit[1]] = {"__ndarray__": edit[2], "dtype": "float64", "shape": [len(edit[2])]}
    return json.dumps(doc).encode()


def edited_native(doc: NativeState, blob: bytes, edit) -> bytes:
    """The same edits where every value is a double: a dropped value or an unknown key changes the layout, a
    value that is no number changes a byte without the checksum, the Python build's array names stand for the
    internal state."""
    kind, key = edit[0], edit[1]
    if kind == "drop":
        if key == "time":
            return blob[:-8]
        doc.values.pop(key, None)
    elif kind == "array":
        doc.x = [float(v) for v in edit[2]]
    elif not isinstance(edit[2], (int, float)) or isinstance(edit[2], bool):
        damaged = bytearray(blob)
        damaged[len(blob) // 2] ^= 0x01
        return bytes(damaged)
    elif key == "time":
        doc.time = float(edit[2])
    elif key in doc.values:
        doc.values[key] = float(edit[2])
    elif key in ("ys", "y", "yp", "out", "acc") and doc.x:
        doc.x[len(key) % len(doc.x)] = float(edit[2])
    else:
        return doc.encode() + struct.pack("<d", float(edit[2]))  # an unknown extra value
    return doc.encode()


def run_program(md, unzip, cb, ops):
    variables = {v.name: v for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="fuzz")
    fmu.instantiate(callbacks=cb)
    states, blobs, results = [], [], []
    time = 0.0

    def read():
        status, values = call(fmu.getReal, outputs)
        return status, (list(values) if status == 0 else None)

    for op in ops:
        kind = op[0]
        res = {}
        if kind == "setup":
            res["status"], _ = call(fmu.setupExperiment, None, op[1], None)
            if res["status"] == 0:
                time = op[1]
        elif kind == "enter":
            res["status"], _ = call(fmu.enterInitializationMode)
        elif kind == "exit":
            res["status"], _ = call(fmu.exitInitializationMode)
        elif kind == "terminate":
            res["status"], _ = call(fmu.terminate)
        elif kind == "step":
            t = time if op[1] is None else op[1]
            res["status"], _ = call(fmu.doStep, t, op[2])
            if res["status"] == 0:
                time = t + op[2]
        elif kind == "get":
            res["status"], res["values"] = read()
        elif kind in ("set", "restore", "restore_edited"):
            before = read()
            if kind == "set":
                v = variables[op[1]]
                setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean}[v.type]
                value = {"Real": float, "Integer": int, "Boolean": bool}[v.type](op[2])
                res["status"], _ = call(setter, [v.valueReference], [value])
            elif not states:
                res["status"], res["skipped"] = 0, True
            elif kind == "restore":
                res["status"], _ = call(fmu.setFMUstate, states[op[1] % len(states)])
            else:
                status, state = call(fmu.deSerializeFMUstate, edited(md, blobs[op[1] % len(blobs)], op[2]))
                res["status"] = status
                if status == 0:
                    res["status"], _ = call(fmu.setFMUstate, state)
                    fmu.freeFMUstate(state)
            after = read()
            if res["status"] >= 2 and before[0] == 0 and after[0] == 0:
                res["changed"] = before[1] != after[1]
        elif kind == "save":
            status, state = call(fmu.getFMUstate)
            res["status"] = status
            if status == 0:
                states.append(state)
                s2, blob = call(fmu.serializeFMUstate, state)
                if s2 == 0:
                    blobs.append(bytes(blob))
        results.append(res)
    for state in states:
        fmu.freeFMUstate(state)
    try:
        fmu.terminate()
    except FMICallException:
        pass
    fmu.freeInstance()
    return results


def main(path):
    md = read_model_description(path)
    unzip = str(unpacked(path))
    cb = callbacks()
    for line in sys.stdin:
        results = run_program(md, unzip, cb, json.loads(line))
        sys.stdout.write(json.dumps(results, allow_nan=True) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main(sys.argv[1])
    sys.stdout.flush()
    # No interpreter teardown with FMUs loaded (see ambex.engine.fmi: pythonfmu frees its state twice at exit).
    import os
    os._exit(0)
