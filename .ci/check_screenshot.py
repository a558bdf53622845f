#!/usr/bin/env python3
"""Checks that each PNG given is a rendered window: big enough and not one flat colour.

Standard library only (zlib + struct): decodes 8-bit RGB/RGBA PNGs without filters' help
beyond what is needed to count distinct colours in a sample of rows.
"""
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG")
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            if depth != 8 or colour not in (2, 6):
                raise SystemExit(f"{path}: expected 8-bit RGB(A), got depth {depth} colour {colour}")
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, channels, rows


for path in sys.argv[1:]:
    w, h, ch, rows = read_png(path)
    colours = set()
    for row in rows[:: max(1, h // 50)]:
        for x in range(0, w * ch, ch * 7):
            colours.add(row[x : x + 3])
    print(f"{path}: {w}x{h}, {len(colours)} distinct colours in the sample")
    if w < 800 or h < 500:
        raise SystemExit(f"{path}: window too small")
    if len(colours) < 20:
        raise SystemExit(f"{path}: looks blank (captured black or one colour)")
