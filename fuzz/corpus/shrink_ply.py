#!/usr/bin/python3
"""Writes a small PLY seed from the head of a real PLY file: the header with the vertex count
set to at most MAX_VERTICES and the later elements (faces) to 0, then as many vertex records
(a Stanford range scan becomes a 4 x 4 range grid over its first vertices), so the seed is a valid file in the real dialect (obj_info lines, property
types) that the reader accepts and the fuzzer can mutate from there.
    shrink_ply.py IN OUT [MAX_VERTICES]
Exits 1 (writing nothing) when the vertex element has list properties or the file is odd."""
import re
import struct
import sys

SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
         "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4,
         "double": 8, "float64": 8}


def main():
    src, dst = sys.argv[1], sys.argv[2]
    limit = int(sys.argv[3]) if len(sys.argv) > 3 else 16
    with open(src, "rb") as f:
        data = f.read(1 << 20)
    end = data.find(b"end_header")
    if end < 0:
        return 1
    end = data.index(b"\n", end) + 1
    lines = data[:end].decode("latin-1").split("\n")
    fmt = next((l.split()[1] for l in lines if l.startswith("format ")), None)
    grid = any(l.startswith("element range_grid") for l in lines)
    cells = 16  # a 4 x 4 grid
    if grid:
        limit = min(limit, cells)
    out, element, record, count = [], None, 0, 0
    for line in lines:
        m = re.match(r"element (\S+) (\d+)", line)
        if line.startswith("obj_info num_cols") or line.startswith("obj_info num_rows"):
            line = " ".join(line.split()[:2] + ["4"])
        elif m:
            element = m.group(1)
            if element == "vertex":
                count = min(int(m.group(2)), limit)
                line = f"element vertex {count}"
            elif element == "range_grid":
                line = f"element range_grid {cells}"
            else:
                line = f"element {element} 0"
        elif line.startswith("property ") and element == "vertex":
            words = line.split()
            if words[1] == "list" or words[1] not in SIZES:
                return 1
            record += SIZES[words[1]]
        out.append(line)
    body = data[end:]
    if fmt == "ascii":
        rows = body.split(b"\n")[:count]
        if len(rows) < count:
            return 1
        body = b"\n".join(rows) + b"\n"
    else:
        if len(body) < count * record:
            return 1
        body = body[: count * record]
    if grid:  # cells 0 .. count-1 see vertices 0 .. count-1, the others nothing
        if fmt == "ascii":
            body += b"".join(b"1 %d\n" % i if i < count else b"0\n" for i in range(cells))
        else:
            order = "<" if fmt == "binary_little_endian" else ">"
            body += b"".join(struct.pack(order + "Bi", 1, i) if i < count else b"\x00"
                             for i in range(cells))
    with open(dst, "wb") as f:
        f.write("\n".join(out).encode("latin-1") + body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
