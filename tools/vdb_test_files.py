#!/usr/bin/python3
"""The OpenVDB test files of cumulo's VDB reader (issue 30, docs/DATA.md), written by OpenVDB
itself: Debian's OpenVDB 10 through python3-openvdb (on /usr/bin/python3), and for the
compression choices pyopenvdb does not expose, tools/vdb_recompress.cpp (built here with g++
against libopenvdb-dev). Beside each file whose grid cumulo reads, NAME.voxels holds the
active voxels OpenVDB itself reads back from the file, sorted by (i, j, k): little-endian
records of three int32 and one float32 (tiles expanded). The tests compare cumulo's reader with
these; they need neither Python nor OpenVDB at run time.

    apt-get install python3-openvdb libopenvdb-dev g++
    /usr/bin/python3 tools/vdb_test_files.py [FOLDER]    # default crates/cumulo/tests/vdb

The files:
- sphere: a fog ball of 0..1 in a float grid "density", 24^3, voxel size 0.1, in OpenVDB 10's
  default compression (blosc + active mask), and as sphere-zip (zip + active mask),
  sphere-none (uncompressed) and sphere-mask (active mask alone), which read as sphere.voxels,
  and sphere-half (half floats);
- torus: a fog torus with its index box across zero, a scale-and-translate transform, quantized
  to 1/256;
- noise: a noise cloud whose active voxels span several leaf and internal nodes, quantized to
  1/64 so that the file stays small;
- tiles: a 16³ block of one value, which OpenVDB keeps as eight active tiles rather than
  leaves, beside a few single voxels;
- two-grids: "density" and a Vec3 grid "v";
- neg-nan: negative values and NaNs, at negative coordinates;
- level-set: OpenVDB's level-set sphere (distances, not densities);
- rotated: a small grid under a rotated transform.
"""
import os
import struct
import subprocess
import sys
import tempfile

import numpy as np
import pyopenvdb as vdb

HERE = os.path.dirname(os.path.abspath(__file__))
D = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "crates", "cumulo", "tests", "vdb")
os.makedirs(D, exist_ok=True)


def ball(n=24):
    """Values 1 at the centre falling to 0 at the radius n/2."""
    c = (n - 1) / 2.0
    idx = np.indices((n, n, n)).astype(np.float32)
    d = np.sqrt(((idx - c) ** 2).sum(axis=0))
    return np.clip(1.0 - d / (n / 2.0), 0.0, 1.0).astype(np.float32)


def torus(nx=40, ny=12, nz=40, major=12.0, minor=5.5):
    i, j, k = np.indices((nx, ny, nz)).astype(np.float32)
    x, y, z = i - (nx - 1) / 2.0, j - (ny - 1) / 2.0, k - (nz - 1) / 2.0
    ring = np.sqrt(x * x + z * z) - major
    d = np.sqrt(ring * ring + y * y)
    return (np.round(np.clip(1.0 - d / minor, 0.0, 1.0) * 256.0) / 256.0).astype(np.float32)


def noise(nx=40, ny=24, nz=40, seed=30):
    """A smooth random field, cut to a blob and quantized to 1/64."""
    rng = np.random.default_rng(seed)
    a = rng.random((nx // 4 + 2, ny // 4 + 2, nz // 4 + 2)).astype(np.float32)
    # Trilinear upsampling of the coarse field.
    gi = [np.linspace(0, s - 2.001, n) for s, n in zip(a.shape, (nx, ny, nz))]
    f = np.zeros((nx, ny, nz), dtype=np.float32)
    x0 = [np.floor(g).astype(int) for g in gi]
    t = [g - x for g, x in zip(gi, x0)]
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (np.where(dx, t[0], 1 - t[0])[:, None, None]
                     * np.where(dy, t[1], 1 - t[1])[None, :, None]
                     * np.where(dz, t[2], 1 - t[2])[None, None, :])
                f += w * a[np.ix_(x0[0] + dx, x0[1] + dy, x0[2] + dz)]
    i, j, k = np.indices((nx, ny, nz)).astype(np.float32)
    r = np.sqrt(((i - nx / 2) / (nx / 2)) ** 2 + ((j - ny / 2) / (ny / 2)) ** 2
                + ((k - nz / 2) / (nz / 2)) ** 2)
    v = np.clip((f - 0.35) * 2.5 * (1.0 - r), 0.0, 1.0)
    return (np.round(v * 64.0) / 64.0).astype(np.float32)


def fog(array, name="density", ijk=(0, 0, 0), voxel=0.1):
    g = vdb.FloatGrid()
    g.copyFromArray(array, ijk=ijk, tolerance=0.0)
    g.name = name
    g.gridClass = vdb.GridClass.FOG_VOLUME
    g.transform = vdb.createLinearTransform(voxelSize=voxel)
    return g


def dump(grid, path):
    """The active voxels OpenVDB reads back, tiles expanded, sorted."""
    voxels = []
    for it in grid.citerOnValues():
        lo, hi = it.min, it.max
        for i in range(lo[0], hi[0] + 1):
            for j in range(lo[1], hi[1] + 1):
                for k in range(lo[2], hi[2] + 1):
                    voxels.append((i, j, k, float(it.value)))
    voxels.sort(key=lambda v: v[:3])
    with open(path, "wb") as f:
        for v in voxels:
            f.write(struct.pack("<iiif", *v))
    return len(voxels)


def write(name, grids, dumped="density"):
    path = os.path.join(D, name + ".vdb")
    vdb.write(path, grids=grids)
    report(name, path, dumped)


def report(name, path, dumped):
    grids, _ = vdb.readAll(path)
    count = ""
    for g in grids:
        if g.name == dumped:
            count = f", {dump(g, os.path.join(D, name + '.voxels'))} active voxels dumped"
    print(f"{name}.vdb: {os.path.getsize(path)} bytes{count}")


def recompress(tool, source, name, flags):
    """`source` rewritten with OpenVDB's compression `flags`: the same voxels as `source`'s
    dump."""
    path = os.path.join(D, name + ".vdb")
    subprocess.run([tool, os.path.join(D, source + ".vdb"), path, str(flags)], check=True)
    report(name, path, "")


def build_recompress():
    out = os.path.join(tempfile.mkdtemp(), "vdb_recompress")
    subprocess.run(["g++", "-std=c++17", "-O1", os.path.join(HERE, "vdb_recompress.cpp"), "-o", out,
                    "-lopenvdb", "-ltbb"], check=True)
    return out


write("sphere", [fog(ball())])
tool = build_recompress()
recompress(tool, "sphere", "sphere-zip", 1 | 2)
recompress(tool, "sphere", "sphere-none", 0)
recompress(tool, "sphere", "sphere-mask", 2)
half = fog(ball())
half.saveFloatAsHalf = True
write("sphere-half", [half])

t = fog(torus(), ijk=(-20, -6, -20), voxel=0.05)
t.transform = vdb.createLinearTransform(
    [[0.05, 0, 0, 0], [0, 0.05, 0, 0], [0, 0, 0.05, 0], [0.3, 1.5, -0.2, 1]])
write("torus", [t])

write("noise", [fog(noise(), ijk=(-20, 110, -60), voxel=0.125)])

tiles = vdb.FloatGrid()
tiles.name = "density"
tiles.gridClass = vdb.GridClass.FOG_VOLUME
tiles.transform = vdb.createLinearTransform(voxelSize=0.1)
tiles.fill((8, 0, -16), (23, 15, -1), 0.5, True)
accessor = tiles.getAccessor()
for ijk, value in [((30, 2, 3), 0.25), ((-5, 7, 1), 1.0), ((24, 0, -16), 0.75)]:
    accessor.setValueOn(ijk, value)
write("tiles", [tiles])

v = vdb.Vec3SGrid()
n = 16
arr = np.zeros((n, n, n, 3), dtype=np.float32)
ii = np.indices((n, n, n)).astype(np.float32)
arr[..., 0], arr[..., 1], arr[..., 2] = ii[0] * 0.5, -ii[1] * 0.25, ii[2] + 1.0
v.copyFromArray(arr, ijk=(4, 4, 4), tolerance=(0.0, 0.0, 0.0))
v.name = "v"
v.transform = vdb.createLinearTransform(voxelSize=0.1)
write("two-grids", [fog(ball(16)), v])

g = vdb.FloatGrid()
g.name = "density"
g.transform = vdb.createLinearTransform(voxelSize=0.1)
acc = g.getAccessor()
for i in range(-10, 10):
    for j in range(-3, 3):
        for k in range(0, 5):
            value = i * 0.37 - j * 1.5 + k * 0.01
            if (i + j + k) % 7 == 0:
                value = float("nan")
            acc.setValueOn((i, j, k), value)
write("neg-nan", [g])

ls = vdb.createLevelSetSphere(radius=1.0, center=(0, 0, 0), voxelSize=0.1)
ls.name = "density"
write("level-set", [ls], dumped="")

r = fog(ball(8))
c, s = np.cos(0.5), np.sin(0.5)
r.transform = vdb.createLinearTransform(
    [[0.1 * c, 0.1 * s, 0, 0], [-0.1 * s, 0.1 * c, 0, 0], [0, 0, 0.1, 0], [0, 0, 0, 1]])
write("rotated", [r], dumped="")
