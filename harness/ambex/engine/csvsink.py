"""The process that appends a run's rows to its CSV and keeps its JSON, so that both stay whole if the run dies.

CsvWriter starts this file as a script (standard library only, no ambex import: it starts fast and
depends on nothing of the run). It reads frames on stdin, each a kind byte, an 8-byte little-endian
length and the body:

    b"R"  CSV text of whole rows          b"M"  the JSON metadata (without rows)
    b"F"  the final JSON metadata; the run closed its results

After each frame the rows are appended and the JSON is replaced (temp file + rename) with "rows" (the
rows in the CSV) and "last_time" (the time of the last row). At the end of the input without an F frame
(the run was killed, even by SIGKILL) it writes "completed": false, "stopped_at": the last row's time and
an error saying so. A frame cut short by the run's death is dropped: the CSV holds whole rows only and
the JSON's row count is the CSV's. It runs in a session of its own, so that Ctrl-C in the terminal or a
kill of the run's process group does not stop it mid-write; it holds the run's folder lock (an inherited
descriptor) until it is done.
"""
import json
import os
import struct
import sys


def _read(stream, n):
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def _write_json(path, meta):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(json.dumps(meta, indent=2, allow_nan=False))
    os.replace(tmp, path)


def main(csv_path, json_path):
    fd = os.open(csv_path, os.O_WRONLY | os.O_APPEND)
    stream = sys.stdin.buffer
    meta, rows, last, final = {}, 0, None, False
    while not final:
        head = _read(stream, 9)
        body = None if head is None else _read(stream, struct.unpack("<Q", head[1:])[0])
        if body is None:
            break
        kind = head[:1]
        if kind == b"R":
            view = memoryview(body)
            while view:
                view = view[os.write(fd, view):]
            rows += body.count(b"\n")
            last_line = body[body.rstrip(b"\n").rfind(b"\n") + 1:]
            last = float(last_line.split(b",", 1)[0])
        else:
            meta = json.loads(body)
            final = kind == b"F"
        meta.update(rows=rows, last_time=last)
        _write_json(json_path, meta)
    os.close(fd)
    if not final:
        meta.update(rows=rows, last_time=last, completed=False, stopped_at=last,
                    error="the run ended without closing its results (killed?); the rows up to stopped_at are whole")
        _write_json(json_path, meta)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
