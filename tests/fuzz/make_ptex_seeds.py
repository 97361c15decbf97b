#!/usr/bin/env python3
# make_ptex_seeds.py: writes the seed corpus of fuzz_ptex: tiny valid Ptex
# files made from scratch with zlib, following ../shared/docs/ptex-format.md
# (sections 3-14 and the writer recipe of 21).  None is derived from the
# reference files; each one is a few hundred bytes and covers one feature:
# the four data types, both mesh types, constant faces, mipmap levels,
# tiled faces (constant and zipped tiles), small and large metadata, edit
# records and an old 24-byte extended header.
#
#   tests/fuzz/make_ptex_seeds.py [OUTDIR]   (default tests/fuzz/corpus/fuzz_ptex)
#
# SPDX-License-Identifier: Apache-2.0
import os
import struct
import sys
import zlib

# data type: (code, element size, struct format)
DT = {"u8": (0, 1, "B"), "u16": (1, 2, "H"), "half": (2, 2, "e"), "f32": (3, 4, "f")}
MT = {"string": 0, "int8": 1, "int16": 2, "int32": 3, "float": 4, "double": 5}


def z(raw, level=6):
    return zlib.compress(raw, level)


class Face:
    """A face: texels[v][u] is a tuple of nch raw values, or const is one tuple."""

    def __init__(self, ulog2, vlog2, texels=None, const=None, adj=(-1, -1, -1, -1),
                 adjedges=(0, 0, 0, 0), subface=False, tiles=None):
        self.ulog2, self.vlog2 = ulog2, vlog2
        self.texels, self.const = texels, const
        self.adj, self.adjedges, self.subface = adj, adjedges, subface
        self.tiles = tiles  # (tile ulog2, tile vlog2) to write the face tiled

    def info(self, const_flag):
        e = 0
        for k, a in enumerate(self.adjedges):
            e |= (a & 3) << (2 * k)
        flags = (1 if const_flag else 0) | (8 if self.subface else 0)
        return struct.pack("<bbBB4i", self.ulog2, self.vlog2, e, flags, *self.adj)


def pack(dt, values):
    return struct.pack("<%d%s" % (len(values), DT[dt][2]), *values)


def block(dt, nch, texels):
    """Zipped (half, float) or diff-zipped (integers) planar data (section 10)."""
    flat = [px for row in texels for px in row]
    planar = [px[c] for c in range(nch) for px in flat]
    if dt in ("u8", "u16"):
        mod = 256 if dt == "u8" else 65536
        prev, out = 0, []
        for x in planar:
            out.append((x - prev) % mod)
            prev = x
        return 2, z(pack(dt, out))
    return 1, z(pack(dt, planar))


def tiled_block(dt, nch, face):
    """Tiled encoding: i8 tu, i8 tv, u32 header size, zlib(header words), tiles."""
    tu, tv = face.tiles
    w, h, tw, th = 1 << face.ulog2, 1 << face.vlog2, 1 << tu, 1 << tv
    words, blobs = [], []
    for ty in range(h // th):
        for tx in range(w // tw):
            t = [row[tx * tw:(tx + 1) * tw] for row in face.texels[ty * th:(ty + 1) * th]]
            first = t[0][0]
            if all(px == first for row in t for px in row):
                data = pack(dt, list(first))
                words.append(len(data))  # encoding 0: constant
            else:
                enc, data = block(dt, nch, t)
                words.append(enc << 30 | len(data))
            blobs.append(data)
    hdr = z(struct.pack("<%dI" % len(words), *words))
    return 3, struct.pack("<bbI", tu, tv, len(hdr)) + hdr + b"".join(blobs)


def reduce_int(texels, tri=False):
    """2x2 integer reduction, truncating (section 11.2); triangles take the
    inverted child between the three upright ones instead (11.3)."""
    h, w = len(texels) // 2, len(texels[0]) // 2
    W = len(texels)
    out = []
    for y in range(h):
        row = []
        for x in range(w):
            a, b = texels[2 * y][2 * x], texels[2 * y][2 * x + 1]
            c = texels[2 * y + 1][2 * x]
            d = texels[W - 1 - 2 * x][W - 1 - 2 * y] if tri else texels[2 * y + 1][2 * x + 1]
            row.append(tuple((a[i] + b[i] + c[i] + d[i]) >> 2 for i in range(len(a))))
        out.append(row)
    return out


def average(dt, texels):
    """Section 11.4 for power-of-two sizes (exact in float32 for these small faces)."""
    flat = [px for row in texels for px in row]
    n = len(flat)
    avg = []
    for c in range(len(flat[0])):
        s = sum(px[c] for px in flat) / n
        avg.append(int(s) if dt in ("u8", "u16") else s)
    return tuple(avg)


def meta_records(items):
    out = b""
    for key, typ, data in items:
        kb = key.encode() + b"\0"
        out += struct.pack("<B", len(kb)) + kb + struct.pack("<BI", MT[typ], len(data)) + data
    return out


def write_ptex(path, mesh, dt, nch, faces, alpha=-1, mipmaps=False, meta=(), borders=(0, 0),
               edgemode=0, edits=None, ext24=False, raw_tables=False):
    code, esize, _ = DT[dt]
    ps = esize * nch
    # reduction order and level count (section 11.1)
    def m(f):
        return 1 if f.const is not None else min(f.ulog2, f.vlog2)
    order = sorted(range(len(faces)), key=lambda i: -m(faces[i]))
    nlevels = 1 + max(0, max(m(f) for f in faces) - 2) if mipmaps else 1
    # per face: its levels (level 0 first) and constant value
    levels_of, consts = [], []
    for f in faces:
        if f.const is not None:
            levels_of.append([])
            consts.append(f.const)
            continue
        lv = [f.texels]
        if mipmaps:
            while min(f.ulog2, f.vlog2) - len(lv) >= 2:
                lv.append(reduce_int(lv[-1], mesh == 0))
        levels_of.append(lv)
        consts.append(average(dt, lv[-1]))
    faceinfo = b"".join(f.info(f.const is not None) for f in faces)
    constdata = b"".join(pack(dt, list(c)) for c in consts)
    level_blobs, level_info = [], []
    for li in range(nlevels):
        ids = range(len(faces)) if li == 0 else [i for i in order if len(levels_of[i]) > li]
        words, blobs = [], []
        for i in ids:
            f = faces[i]
            if f.const is not None:
                words.append(0)
                blobs.append(b"")
                continue
            if li == 0 and f.tiles:
                enc, data = tiled_block(dt, nch, f)
            else:
                enc, data = block(dt, nch, levels_of[i][li])
            words.append(enc << 30 | len(data))
            blobs.append(data)
        hdr = z(struct.pack("<%dI" % len(words), *words)) if words else z(b"")
        blob = hdr + b"".join(blobs)
        level_blobs.append(blob)
        level_info.append(struct.pack("<QII", len(blob), len(hdr), len(words)))
    small = [x for x in meta if len(x[2]) <= 1024]
    large = [x for x in meta if len(x[2]) > 1024]
    mz = z(meta_records(small)) if small else b""
    lmd_hdr, lmd_data = b"", b""
    for key, typ, data in large:
        blob = z(data)
        kb = key.encode() + b"\0"
        lmd_hdr += struct.pack("<B", len(kb)) + kb + struct.pack("<BII", MT[typ], len(data), len(blob))
        lmd_data += blob
    lmdz = z(lmd_hdr) if large else b""
    fiz, cdz = z(faceinfo), z(constdata)
    body = fiz + cdz + b"".join(level_info) + b"".join(level_blobs)
    if meta:
        body += mz + b"\0" * 8 + lmdz + lmd_data
    extsize = 24 if ext24 else 40
    leveldatasize = sum(len(b) for b in level_blobs)
    filesize = 64 + extsize + len(body)
    edit_bytes = b""
    if edits:
        for e in edits:
            if e[0] == "face":
                _, fid, f = e
                if f.const is not None:
                    payload = struct.pack("<I", fid) + f.info(True) + struct.pack("<I", 0) + pack(dt, list(f.const))
                else:
                    raw_enc, _ = block(dt, nch, f.texels)
                    flat = [px for row in f.texels for px in row]
                    planar = [px[c] for c in range(nch) for px in flat]
                    if dt in ("u8", "u16"):
                        mod, prev, out = (256 if dt == "u8" else 65536), 0, []
                        for x in planar:
                            out.append((x - prev) % mod)
                            prev = x
                        planar = out
                    data = z(pack(dt, planar), 0)
                    payload = (struct.pack("<I", fid) + f.info(False) + struct.pack("<I", raw_enc << 30 | len(data))
                               + pack(dt, list(average(dt, f.texels))) + data)
                edit_bytes += struct.pack("<BI", 0, len(payload)) + payload
            else:
                recs = meta_records(e[1])
                zz = z(recs, 0)
                payload = struct.pack("<II", len(zz), len(recs)) + zz
                edit_bytes += struct.pack("<BI", 1, len(payload)) + payload
    if raw_tables:
        # the "Ptx!" form fuzz_ptex compresses itself (see fuzz_ptex.c)
        # (editdatapos stays that of the compressed file the target makes)
        body = faceinfo + constdata + body[len(fiz) + len(cdz):]
    header = struct.pack("<IIIIiHHIIIIIIQII", 0x78657450, 1, mesh, code, alpha, nch, nlevels,
                         len(faces), extsize, len(fiz), len(cdz), 16 * nlevels, 4, leveldatasize,
                         len(mz) if meta else 0, len(meta_records(small)) if small else 0)
    ext = struct.pack("<HHHHIIQQQ", borders[0], 0, borders[1], edgemode, len(lmdz),
                      len(lmd_hdr), len(lmd_data), len(edit_bytes), filesize)
    ext = ext[:extsize]
    if raw_tables:
        header = b"Ptx!" + header[4:32] + struct.pack("<II", len(faceinfo), len(constdata)) + header[40:]
    with open(path, "wb") as out:
        out.write(header + ext + body + edit_bytes)


def ramp(ulog2, vlog2, nch, scale, mod):
    w, h = 1 << ulog2, 1 << vlog2
    return [[tuple((x * scale + y * 3 * scale + c * 7) % mod for c in range(nch)) for x in range(w)]
            for y in range(h)]


def framp(ulog2, vlog2, nch):
    w, h = 1 << ulog2, 1 << vlog2
    return [[tuple(0.25 * x - 0.125 * y + 0.5 * c for c in range(nch)) for x in range(w)]
            for y in range(h)]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "corpus", "fuzz_ptex")
    os.makedirs(out, exist_ok=True)
    Q, T = 1, 0
    w = lambda name, *a, **k: write_ptex(os.path.join(out, name), *a, **k)

    w("quad_u8_1face.ptx", Q, "u8", 1, [Face(2, 2, ramp(2, 2, 1, 17, 256))])
    # two neighbours, one constant, mipmaps (an 8x8 face has one reduction)
    w("quad_u16_mip.ptx", Q, "u16", 3,
      [Face(3, 3, ramp(3, 3, 3, 4099, 65536), adj=(-1, 1, -1, -1), adjedges=(0, 3, 0, 0)),
       Face(2, 2, const=(100, 200, 300), adj=(-1, -1, -1, 0), adjedges=(0, 0, 0, 1))],
      mipmaps=True, meta=[("PtexSeed:kind", "string", b"mip\0")])
    w("quad_half_rgba.ptx", Q, "half", 4, [Face(2, 1, framp(2, 1, 4))], alpha=3,
      borders=(1, 2), edgemode=1)
    w("tri_f32.ptx", T, "f32", 1,
      [Face(2, 2, framp(2, 2, 1), adj=(1, -1, -1, -1), adjedges=(1, 0, 0, 0)),
       Face(2, 2, const=(0.5,), adj=(-1, 0, -1, -1), adjedges=(0, 0, 0, 0))])
    w("tri_u8_mip.ptx", T, "u8", 2, [Face(3, 3, ramp(3, 3, 2, 9, 256))], mipmaps=True)
    # 256 x 256 uint16: tiled in two 256 x 128 tiles (section 10), one
    # constant and one a ramp that difference coding makes tiny
    big = [[(7,) for x in range(256)] for y in range(128)] + \
          [[((x * 11) % 65536,) for x in range(256)] for y in range(128)]
    w("quad_u16_tiled.ptx", Q, "u16", 1, [Face(8, 8, big, tiles=(8, 7))])
    # subfaces of a triangle next to a quad, with metadata of every type
    # and one large item (over 1024 bytes)
    meta = [("s", "string", b"hello\0"), ("e", "string", b"\0"),
            ("i8", "int8", bytes([1, 2, 255])), ("i16", "int16", struct.pack("<3h", -1, 0, 7)),
            ("i32", "int32", struct.pack("<i", 123456)), ("f", "float", struct.pack("<2f", 1.5, -2)),
            ("d", "double", struct.pack("<d", 0.1)), ("big", "int8", bytes(1100))]
    sub = [Face(2, 2, ramp(2, 2, 1, 5 + i, 256), adj=((i + 1) % 3, -1, -1, (i + 2) % 3),
                adjedges=(3, 0, 0, 0), subface=True) for i in range(3)]
    w("quad_subfaces_meta.ptx", Q, "u8", 1, sub + [Face(1, 2, ramp(1, 2, 1, 3, 256))], meta=meta)
    # an incremental save: face 0 replaced at a new resolution, face 1 by a
    # constant, and a metadata item added (section 14)
    w("quad_u8_edits.ptx", Q, "u8", 3,
      [Face(2, 2, ramp(2, 2, 3, 13, 256)), Face(2, 2, ramp(2, 2, 3, 29, 256))],
      meta=[("a", "string", b"x\0")],
      edits=[("face", 0, Face(3, 1, ramp(3, 1, 3, 31, 256))), ("face", 1, Face(2, 2, const=(9, 8, 7))),
             ("meta", [("edited", "int32", struct.pack("<i", 1))])])
    # a 2009-era layout: 24-byte extended header, no edit position
    w("quad_u8_ext24.ptx", Q, "u8", 1, [Face(1, 1, ramp(1, 1, 1, 60, 256))], ext24=True)
    # the same kinds of file with the face table and constant block left
    # uncompressed, for fuzz_ptex's "Ptx!" inputs
    w("raw_quad_u16_mip.ptx", Q, "u16", 3,
      [Face(3, 3, ramp(3, 3, 3, 4099, 65536), adj=(-1, 1, -1, -1), adjedges=(0, 3, 0, 0)),
       Face(2, 2, const=(100, 200, 300), adj=(-1, -1, -1, 0), adjedges=(0, 0, 0, 1))],
      mipmaps=True, meta=[("k", "string", b"v\0")], raw_tables=True)
    w("raw_tri_u8_mip.ptx", T, "u8", 2, [Face(3, 3, ramp(3, 3, 2, 9, 256))], mipmaps=True,
      raw_tables=True)
    w("raw_quad_u16_tiled.ptx", Q, "u16", 1, [Face(8, 8, big, tiles=(8, 7))], raw_tables=True)
    w("raw_quad_u8_edits.ptx", Q, "u8", 3,
      [Face(2, 2, ramp(2, 2, 3, 13, 256)), Face(2, 2, ramp(2, 2, 3, 29, 256))],
      meta=[("a", "string", b"x\0")],
      edits=[("face", 0, Face(3, 1, ramp(3, 1, 3, 31, 256))), ("face", 1, Face(2, 2, const=(9, 8, 7)))],
      raw_tables=True)
    w("raw_quad_half_subfaces.ptx", Q, "half", 4,
      [Face(2, 1, framp(2, 1, 4), subface=True, adj=(1, -1, -1, 1)),
       Face(1, 1, framp(1, 1, 4), subface=True, adj=(0, -1, -1, 0))], alpha=0, raw_tables=True)


if __name__ == "__main__":
    main()
