#!/usr/bin/env python3
"""Writes the seed corpora of tests/fuzz/corpus/<target>/ from the real files in tests/data and
samples/ (cut to a few hundred points or faces so each seed stays small). Files named valid-* are
well-formed and must be accepted by their parser (test_fuzz_replay checks it). The pm seeds are
written by make_pm_seeds.cpp (they need the library); this script leaves them alone. Run from anywhere: python3 tests/fuzz/make_seeds.py"""
import os
import shutil
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(ROOT, "tests", "data")
SAMPLES = os.path.join(ROOT, "samples")
OUT = os.path.join(ROOT, "tests", "fuzz", "corpus")


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def las_cut(path, n):
    """Header + VLRs + the first n point records, with the point count patched (LAS 1.0-1.3)."""
    b = open(path, "rb").read()
    offset = struct.unpack_from("<I", b, 96)[0]
    rec = struct.unpack_from("<H", b, 105)[0]
    out = bytearray(b[: offset + n * rec])
    struct.pack_into("<I", out, 107, n)
    struct.pack_into("<5I", out, 111, n, 0, 0, 0, 0)  # points by return
    return bytes(out), b


def las14(path, n, wkt):
    """The same points as LAS 1.4 (375-byte header, 64-bit counts) with an OGC WKT EVLR after them."""
    small, _ = las_cut(path, n)
    hs = struct.unpack_from("<H", small, 94)[0]
    offset = struct.unpack_from("<I", small, 96)[0]
    rec = struct.unpack_from("<H", small, 105)[0]
    head = bytearray(small[:hs]) + bytearray(375 - hs)
    head[25] = 4
    struct.pack_into("<H", head, 94, 375)
    struct.pack_into("<I", head, 96, offset + (375 - hs))
    vlrs = small[hs:offset]
    points = small[offset : offset + n * rec]
    evlr_start = 375 + len(vlrs) + len(points)
    struct.pack_into("<QQIQ", head, 227, 0, evlr_start, 1, n)
    struct.pack_into("<Q", head, 255, n)
    body = wkt.encode() + b"\0"
    evlr = struct.pack("<H16sHQ32s", 0, b"LASF_Projection", 2112, len(body), b"wkt") + body
    return bytes(head) + vlrs + points + evlr


def las_points(path, n):
    b = open(path, "rb").read()
    offset = struct.unpack_from("<I", b, 96)[0]
    rec = struct.unpack_from("<H", b, 105)[0]
    scale = struct.unpack_from("<3d", b, 131)
    off = struct.unpack_from("<3d", b, 155)
    pts = []
    for i in range(n):
        x, y, z = struct.unpack_from("<3i", b, offset + i * rec)
        pts.append((x * scale[0] + off[0], y * scale[1] + off[1], z * scale[2] + off[2]))
    return pts


def off_cut(path, nv_keep):
    """The first nv_keep vertices of an OFF file and the faces that use only them."""
    words = [l.split("#")[0] for l in open(path).read().splitlines()]
    toks = " ".join(words[1:]).split()
    nv, nf = int(toks[0]), int(toks[1])
    pos = 3
    verts = [tuple(toks[pos + 3 * i : pos + 3 * i + 3]) for i in range(nv)]
    pos += 3 * nv
    faces = []
    for _ in range(nf):
        k = int(toks[pos])
        f = [int(t) for t in toks[pos + 1 : pos + 1 + k]]
        pos += 1 + k
        if all(v < nv_keep for v in f):
            faces.append(f)
    return verts[:nv_keep], faces


def main():
    wkt = open(os.path.join(SAMPLES, "blanca.prj")).read().strip()
    # LAS: two real files cut to 40 points (1.2, formats 0 and 3), one as 1.4 with a WKT EVLR, a truncation.
    hay, hay_full = las_cut(os.path.join(SAMPLES, "Haystack_Rock.las"), 40)
    put("las", "valid-haystack-40.las", hay)
    urban, _ = las_cut(os.path.join(DATA, "cgal_urban.las"), 40)
    put("las", "valid-urban-40.las", urban)
    put("las", "valid-haystack-14-wkt.las", las14(os.path.join(SAMPLES, "Haystack_Rock.las"), 20, wkt))
    put("las", "truncated-haystack.las", hay_full[:2000])

    # XYZ/CSV/PTS: the same real points as text in the layouts the reader documents.
    pts = las_points(os.path.join(SAMPLES, "Haystack_Rock.las"), 30)
    put("xyz", "valid-space.xyz", "".join("%.3f %.3f %.3f\n" % p for p in pts))
    put("xyz", "valid-header.csv", "x,y,z,intensity\n" + "".join("%.3f,%.3f,%.3f,17\n" % p for p in pts))
    put("xyz", "valid-count.pts", "%d\n" % len(pts) + "".join("%.3f\t%.3f\t%.3f\n" % p for p in pts))
    put("xyz", "valid-comments.xyz", "# exported\n\n" + "".join("%.3f;%.3f;%.3f # ok\r\n" % p for p in pts[:10]))

    # Meshes: the start of cgal_cow.off as OFF, ASCII PLY, binary PLY and OBJ.
    verts, faces = off_cut(os.path.join(DATA, "cgal_cow.off"), 60)
    off = "OFF\n%d %d 0\n" % (len(verts), len(faces)) + "".join(" ".join(v) + "\n" for v in verts)
    off += "".join("%d %s\n" % (len(f), " ".join(map(str, f))) for f in faces)
    put("mesh", "valid-cow.off", off)
    ply_head = "ply\nformat %s 1.0\ncomment from cgal_cow.off\nelement vertex %d\nproperty float x\nproperty float y\n" \
               "property float z\nelement face %d\nproperty list uchar int vertex_indices\nend_header\n"
    ply = ply_head % ("ascii", len(verts), len(faces)) + "".join(" ".join(v) + "\n" for v in verts)
    ply += "".join("%d %s\n" % (len(f), " ".join(map(str, f))) for f in faces)
    put("mesh", "valid-cow-ascii.ply", ply)
    binply = (ply_head % ("binary_little_endian", len(verts), len(faces))).encode()
    binply += b"".join(struct.pack("<3f", *map(float, v)) for v in verts)
    binply += b"".join(struct.pack("<B%di" % len(f), len(f), *f) for f in faces)
    put("mesh", "valid-cow-binary.ply", binply)
    obj = "# cow\n" + "".join("v %s\n" % " ".join(v) for v in verts)
    obj += "".join("f %s\n" % " ".join("%d/%d" % (i + 1, i + 1) for i in f) for f in faces[: len(faces) // 2])
    obj += "".join("f %s\n" % " ".join(str(i - len(verts)) for i in f) for f in faces[len(faces) // 2 :])
    put("mesh", "valid-cow.obj", obj)

    # Quantized-mesh tiles: the real tiles as they are (all small).
    for name in sorted(os.listdir(os.path.join(DATA, "qmesh"))):
        put("qmesh", "valid-" + name, open(os.path.join(DATA, "qmesh", name), "rb").read())

    # Requests: selector byte (parser, see fuzz_request.cpp) + the text a route would pass.
    reqs = {
        "valid-bbox": "\0-105.6,37.5,-105.4,37.7",
        "valid-tile": "\x01" + "12/1234/987",
        "valid-refine": "\x02" + '{"bbox":[5.9,49.5,6.2,49.8],"max_error":0.5}',
        "valid-upload": "\x03" + "name=Blanca Peak&format=las&crs=EPSG:26913+5703&target_error=0.5&max_zoom=14&anneal_seconds=1",
        "valid-mesh": "\x04" + "bbox=5.9,49.5,6.2,49.8&max_error=2&format=ply",
        "valid-accept": "\x05" + "application/vnd.quantized-mesh;extensions=octvertexnormals-watermask-metadata,application/json;q=0.9",
        "valid-crs": "\x06" + "EPSG:4326+5773",
        "valid-id": "\x07" + "17",
        "bad-bbox": "\0" + "1e999,0,1,nan",
        "bad-tile": "\x01" + "25/0/-1",
    }
    for name, text in reqs.items():
        put("request", name, text.encode("latin-1"))


if __name__ == "__main__":
    main()
