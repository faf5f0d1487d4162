#!/usr/bin/python3
"""OpenVDB 10 files for checking a VDB reader (issue 30, docs/DATA.md), written by OpenVDB
itself (Debian's python3-openvdb, on /usr/bin/python3), each beside a JSON dump of the active
voxels OpenVDB reads back from it (coordinates and values: the reference a reader is compared
with). Not yet used by a test: cumulo has no VDB reader (vdb-rs 0.6 was tried on these files;
docs/DATA.md has what it did).

    /usr/bin/python3 tools/vdb_test_files.py [FOLDER]    # default /tmp/cumulo-vdb

- a_density: a fog ball of 0..1 in a float grid "density", 32^3, voxel size 0.1, OpenVDB 10's
  default compression (blosc + the active mask);
- b_density_half: the same saved as half floats;
- c_two_grids: "density" and a Vec3 grid "v";
- d_neg_nan: negative values, NaNs and negative coordinates.

pyopenvdb has no choice of compression: the zip and uncompressed variants need OpenVDB's C++
API (io::File::setCompression).
"""
import json, math, os, sys
import numpy as np
import pyopenvdb as vdb

D = sys.argv[1] if len(sys.argv) > 1 else "/tmp/cumulo-vdb"
os.makedirs(D, exist_ok=True)


def ball(n=32):
    # dense ball of values 0..1 (1 at centre, 0 at radius), origin at index (0,0,0)
    a = np.zeros((n, n, n), dtype=np.float32)
    c = (n - 1) / 2.0
    r = n / 2.0
    idx = np.indices((n, n, n)).astype(np.float32)
    d = np.sqrt(((idx - c) ** 2).sum(axis=0))
    a = np.clip(1.0 - d / r, 0.0, 1.0).astype(np.float32)
    return a


def density_grid(name="density"):
    g = vdb.FloatGrid()
    g.copyFromArray(ball(), ijk=(0, 0, 0), tolerance=0.0)
    g.name = name
    g.gridClass = vdb.GridClass.FOG_VOLUME
    g.transform = vdb.createLinearTransform(voxelSize=0.1)
    return g


def dump(grids, path):
    out = {}
    for g in grids:
        vox = []
        for it in g.citerOnValues():
            if it.count != 1:
                # tile: expand (not expected in these files)
                lo, hi = it.min, it.max
                for i in range(lo[0], hi[0] + 1):
                    for j in range(lo[1], hi[1] + 1):
                        for k in range(lo[2], hi[2] + 1):
                            vox.append([[i, j, k], conv(it.value)])
                continue
            vox.append([list(it.min), conv(it.value)])
        vox.sort(key=lambda v: tuple(v[0]))
        out[g.name] = {
            "type": g.valueTypeName,
            "voxel_size": list(g.transform.voxelSize()),
            "active": g.activeVoxelCount(),
            "voxels": vox,
        }
    with open(path, "w") as f:
        json.dump(out, f)


def conv(v):
    if isinstance(v, tuple):
        return [conv(x) for x in v]
    if isinstance(v, float) and math.isnan(v):
        return "NaN"
    return v


def write(name, grids):
    p = os.path.join(D, name + ".vdb")
    vdb.write(p, grids=grids)
    # read back to dump exactly what is in the file (after any half conversion)
    back = vdb.readAll(p)[0]
    dump(back, os.path.join(D, name + ".json"))
    meta = vdb.readAllGridMetadata(p)
    print(name, os.path.getsize(p), "bytes",
          [(m.name, m.metadata.get("file_compression"), m.metadata.get("is_saved_as_half_float")) for m in meta])


# (a) default (OpenVDB default compression)
write("a_density", [density_grid()])

# (b) half float variant (pyopenvdb has no compression flag; uncompressed/zip made by write_nocomp.cpp)
g = density_grid()
g.saveFloatAsHalf = True
write("b_density_half", [g])

# (c) two grids: density float + v Vec3S
v = vdb.Vec3SGrid()
n = 16
arr = np.zeros((n, n, n, 3), dtype=np.float32)
ii = np.indices((n, n, n)).astype(np.float32)
arr[..., 0] = ii[0] * 0.5
arr[..., 1] = -ii[1] * 0.25
arr[..., 2] = ii[2] + 1.0
v.copyFromArray(arr, ijk=(4, 4, 4), tolerance=(0.0, 0.0, 0.0))
v.name = "v"
v.transform = vdb.createLinearTransform(voxelSize=0.1)
write("c_two_grids", [density_grid(), v])

# (d) negative + NaN values, including negative coordinates
g = vdb.FloatGrid()
g.name = "density"
g.transform = vdb.createLinearTransform(voxelSize=0.1)
acc = g.getAccessor()
for i in range(-10, 10):
    for j in range(-3, 3):
        for k in range(0, 5):
            val = (i * 0.37 - j * 1.5 + k * 0.01)
            if (i + j + k) % 7 == 0:
                val = float("nan")
            acc.setValueOn((i, j, k), val)
write("d_neg_nan", [g])
