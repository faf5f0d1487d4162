#!/usr/bin/python3
"""The grid a path tracer renders for a physical-lighting scene drawn from an OpenVDB file
(`[source] vdb`, issue 30): the voxels OpenVDB itself reads from the file (Debian's
python3-openvdb, on /usr/bin/python3), times the scene's `physical.extinction`, over the box
`cumulo export-density` gives the scene (the grid's box, scaled and placed by cumulo), at the
file's own voxels rather than cumulo's reduced grid. tools/mitsuba_reference.py then renders
it (tools/physical_references.sh runs both for the scenes named vdb-*).

    cumulo export-density --settings SCENE.toml -o cumulo.f32     # for the box, camera, sun, sky
    /usr/bin/python3 tools/vdb_reference.py SCENE.toml cumulo.f32 -o openvdb.f32
    python3 tools/mitsuba_reference.py openvdb.f32 -o SCENE-reference.exr
"""
import argparse
import json
import os
import tomllib

import numpy as np
import pyopenvdb as vdb


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", help="the scene's settings (its [source] vdb and [physical])")
    parser.add_argument("exported", help="cumulo export-density's grid of the scene (its .json sidecar beside it)")
    parser.add_argument("-o", "--output", required=True, help="the .f32 grid to write (and its .json)")
    args = parser.parse_args()
    with open(args.scene, "rb") as file:
        scene = tomllib.load(file)
    source = scene["source"]
    path = os.path.join(os.path.dirname(args.scene), source["vdb"])
    grid = vdb.read(path, source.get("vdb_grid", "density"))
    extinction = scene.get("physical", {}).get("extinction", 4.0)
    (i0, j0, k0), (i1, j1, k1) = grid.evalActiveVoxelBoundingBox()
    dims = (i1 - i0 + 1, j1 - j0 + 1, k1 - k0 + 1)
    values = np.zeros(dims, dtype=np.float32)
    grid.copyToArray(values, ijk=(i0, j0, k0))
    # Only active voxels hold density (cumulo's reading): inactive ones are 0.
    mask = np.zeros(dims, dtype=bool)
    for item in grid.citerOnValues():
        lo, hi = item.min, item.max
        mask[lo[0] - i0:hi[0] - i0 + 1, lo[1] - j0:hi[1] - j0 + 1, lo[2] - k0:hi[2] - k0 + 1] = True
    sigma = np.where(mask, values, 0.0).astype(np.float32) * np.float32(extinction)
    with open(args.exported[: -len(".f32")] + ".json") as file:
        sidecar = json.load(file)
    sidecar["dims"] = list(dims)
    sidecar["source"] = f"OpenVDB {vdb.LIBRARY_VERSION} read of {source['vdb']}, times {extinction}"
    # Mitsuba's order: [z][y][x], x fastest.
    np.ascontiguousarray(sigma.transpose(2, 1, 0)).astype("<f4").tofile(args.output)
    with open(args.output[: -len(".f32")] + ".json", "w") as file:
        json.dump(sidecar, file, indent=1)
    print(f"{args.output}: {dims[0]}x{dims[1]}x{dims[2]} voxels of OpenVDB's, sigma_t up to {sigma.max():.3f}")


main()
