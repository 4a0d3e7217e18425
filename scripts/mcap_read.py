#!/usr/bin/env python3
"""Reads an MCAP file with the standard library alone (no `mcap` package): its channels and
messages, in file order, for CI's checks of the flight recorders (scripts/firmware.sh).

Reads the records of the data section, uncompressed chunks included; a compressed chunk is an
error naming its compression. JSON messages are decoded; `foxglove.Log` (protobuf) messages
are decoded to their level and text.

    python3 scripts/mcap_read.py FILE        # prints the message count per topic
"""
import json
import struct
import sys

MAGIC = b"\x89MCAP0\r\n"


def _string(b, i):
    (n,) = struct.unpack_from("<I", b, i)
    return b[i + 4 : i + 4 + n].decode(), i + 4 + n


def _varint(b, i):
    v, shift = 0, 0
    while True:
        c = b[i]
        i += 1
        v |= (c & 0x7F) << shift
        shift += 7
        if c < 0x80:
            return v, i


def log_message(data):
    """A foxglove.Log's level (field 2) and message (field 3)."""
    i, level, text = 0, 0, ""
    while i < len(data):
        key, i = _varint(data, i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            v, i = _varint(data, i)
            level = v if field == 2 else level
        elif wire == 2:
            n, i = _varint(data, i)
            if field == 3:
                text = data[i : i + n].decode()
            i += n
        elif wire == 5:
            i += 4
        elif wire == 1:
            i += 8
        else:
            raise ValueError(f"foxglove.Log: wire type {wire} at byte {i}")
    return level, text


def _records(b, i, end, path):
    while i < end:
        op, n = struct.unpack_from("<BQ", b, i)
        body = b[i + 9 : i + 9 + n]
        if len(body) < n:
            raise ValueError(f"{path}: a record of {n} bytes at {i} runs past the end (an unfinished file?)")
        i += 9 + n
        if op == 0x06:  # chunk
            _, _, _, _ = struct.unpack_from("<QQQI", body, 0)
            comp, j = _string(body, 28)
            if comp:
                raise ValueError(f"{path}: a chunk compressed with {comp!r}, which this reader does not read")
            (m,) = struct.unpack_from("<Q", body, j)
            yield from _records(body, j + 8, j + 8 + m, path)
        else:
            yield op, body
        if op == 0x02:  # footer
            return


def read(path):
    """The file's messages as (topic, schema name, log time ns, decoded message) in file order."""
    b = open(path, "rb").read()
    if not b.startswith(MAGIC):
        raise ValueError(f"{path}: not an MCAP file (no magic)")
    schemas, channels, out, footer = {}, {}, [], False
    for op, body in _records(b, len(MAGIC), len(b), path):
        if op == 0x03:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, _ = _string(body, 2)
            schemas[sid] = name
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, j = _string(body, 4)
            encoding, _ = _string(body, j)
            channels[cid] = (topic, schemas.get(sid, ""), encoding)
        elif op == 0x05:
            cid, _, log_time, _ = struct.unpack_from("<HIQQ", body, 0)
            topic, schema, encoding = channels[cid]
            data = body[22:]
            if encoding == "json":
                msg = json.loads(data)
            elif schema == "foxglove.Log":
                msg = log_message(data)
            else:
                msg = data
            out.append((topic, schema, log_time, msg))
        elif op == 0x02:
            footer = True
    if not footer:
        raise ValueError(f"{path}: no footer (the writer did not finish the file)")
    return out


if __name__ == "__main__":
    counts = {}
    for topic, schema, _, _ in read(sys.argv[1]):
        counts[(topic, schema)] = counts.get((topic, schema), 0) + 1
    for (topic, schema), n in sorted(counts.items()):
        print(f"{topic}\t{schema}\t{n}")
