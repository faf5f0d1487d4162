#!/usr/bin/env python3
"""Path-traced references for cumulo's physical lighting (docs/PHYSICAL.md).

Renders a grid written by `cumulo export-density` with Mitsuba 3's volumetric path tracer:
a heterogeneous medium whose extinction is the exported grid (trilinear, as cumulo samples
it), the sidecar's single-scattering albedo and two-lobe Henyey-Greenstein phase, a
directional sun with the sidecar's irradiance, and the sidecar's sky: `sky.top` straight up,
`sky.bottom` at and below the horizon, linear in the direction's height between (cumulo's
`sky_radiance`; an environment map of 512 rows where the two differ). Multiple
scattering is simulated to `--max-depth` bounces. The output is a linear RGB EXR.

With `--coverage`, the output is the grid's coverage instead (1 - transmittance along each
pixel's ray, the same value in R, G and B): the medium made purely absorbing, no sun, a sky of
radiance 1, so a pixel reads its ray's transmittance. The physical tests compare cumulo's
silhouette (its alpha) with it.

    pip install mitsuba numpy   # plus `apt-get install libllvm19` for the fast llvm_ad_rgb variant;
                                # without it, pass --variant scalar_rgb (llvm_ad_rgb aborts on LLVM 15)
    cumulo export-density --settings scene.toml -o scene.f32
    python3 tools/mitsuba_reference.py scene.f32 -o scene-reference.exr --size 128x72 --spp 1024
    python3 tools/mitsuba_reference.py scene.f32 -o scene-coverage.exr --coverage --spp 1024
"""

import argparse
import json
import math
import sys

import numpy as np


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("grid", help="the .f32 grid (its .json sidecar sits next to it)")
    parser.add_argument("-o", "--output", required=True, help="the reference .exr")
    parser.add_argument("--size", default="128x72", help="WIDTHxHEIGHT")
    parser.add_argument("--spp", type=int, default=1024, help="samples per pixel")
    parser.add_argument("--max-depth", type=int, default=512, help="longest path")
    parser.add_argument("--coverage", action="store_true",
                        help="write 1 - transmittance instead of the lit image")
    parser.add_argument("--variant", default=None, help="Mitsuba variant (default: llvm_ad_rgb, else scalar_rgb)")
    return parser.parse_args()


def choose_variant(mi, wanted):
    for variant in ([wanted] if wanted else ["llvm_ad_rgb", "scalar_rgb"]):
        try:
            mi.set_variant(variant)
            # The LLVM variants load libLLVM lazily: make them prove they work.
            mi.Float(1.0) + mi.Float(1.0)
            return variant
        except Exception as error:  # noqa: BLE001 - try the next variant
            print(f"variant {variant} unavailable: {error}", file=sys.stderr)
    sys.exit("no usable Mitsuba variant")


def sky_emitter(mi, top, bottom, rows=512):
    """cumulo's sky, mix(bottom, top, saturate(d.y)): constant where top = bottom, else an
    environment map whose rows run from straight up (row 0, Mitsuba's +y) to straight down."""
    if np.allclose(top, bottom):
        return {"type": "constant", "radiance": {"type": "rgb", "value": list(top)}}
    theta = (np.arange(rows) + 0.5) / rows * np.pi
    height = np.clip(np.cos(theta), 0.0, 1.0)[:, None]
    row = np.array(bottom)[None, :] * (1.0 - height) + np.array(top)[None, :] * height
    image = np.repeat(row[:, None, :], 4, axis=1).astype(np.float32)
    return {"type": "envmap", "bitmap": mi.Bitmap(image)}


def main():
    args = parse_args()
    import mitsuba as mi

    variant = choose_variant(mi, args.variant)
    with open(args.grid[: -len(".f32")] + ".json") as file:
        sidecar = json.load(file)
    nx, ny, nz = sidecar["dims"]
    grid = np.fromfile(args.grid, dtype="<f4")
    if grid.size != nx * ny * nz:
        sys.exit(f"{args.grid}: {grid.size} values, the sidecar says {nx}x{ny}x{nz}")
    # Mitsuba's grids are [z][y][x][channel], x fastest: the exported order.
    grid = grid.reshape(nz, ny, nx, 1)
    lo = np.array(sidecar["bounds_min"], dtype=float)
    hi = np.array(sidecar["bounds_max"], dtype=float)
    sky_top, sky_bottom = sidecar["sky"]["top"], sidecar["sky"]["bottom"]
    medium = sidecar["medium"]
    width, height = (int(v) for v in args.size.split("x"))
    camera = sidecar["camera"]
    if camera.get("paper_framing"):
        sys.exit("the scene uses camera.paper_framing, a stretched framing no pinhole camera has: turn it off")
    T = mi.ScalarTransform4f
    center, half = (lo + hi) / 2, (hi - lo) / 2
    to_sun = np.array(sidecar["sun"]["direction_to_sun"], dtype=float)
    cloud_medium = {
        "type": "heterogeneous",
        "id": "cloud_medium",
        # Coverage: nothing scatters, so a path reaches the sky only unscattered.
        "albedo": 0.0 if args.coverage else medium["albedo"],
        "sigma_t": {
            "type": "gridvolume",
            "grid": mi.VolumeGrid(grid.astype(np.float32)),
            "filter_type": "trilinear",
            # The grid's unit cube onto the world box.
            "to_world": T().translate(lo.tolist()).scale((hi - lo).tolist()),
        },
        "scale": 1.0,
        # blendphase: (1 - weight) * phase1 + weight * phase2.
        "phase": {
            "type": "blendphase",
            "weight": medium["forward_weight"],
            "phase1": {"type": "hg", "g": medium["back_g"]},
            "phase2": {"type": "hg", "g": medium["forward_g"]},
        },
    }
    eye = np.array(camera["position"], dtype=float)
    # A camera inside the box starts its rays in the medium.
    inside = bool(np.all(eye > lo) and np.all(eye < hi))
    sensor_medium = {"medium": {"type": "ref", "id": "cloud_medium"}} if inside else {}
    if args.coverage:
        sun = {"type": "directional", "direction": (-to_sun).tolist(),
               "irradiance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}
        sky = {"type": "constant", "radiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}}
    else:
        sun = {"type": "directional", "direction": (-to_sun).tolist(),
               "irradiance": {"type": "rgb", "value": sidecar["sun"]["irradiance"]}}
        sky = sky_emitter(mi, sky_top, sky_bottom)
    scene = mi.load_dict({
        "cloud_medium": cloud_medium,
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": args.max_depth, "rr_depth": args.max_depth},
        "sensor": {
            "type": "perspective",
            "fov": camera["fov_y_degrees"],
            "fov_axis": "y",
            "to_world": T().look_at(origin=camera["position"], target=camera["target"], up=camera["up"]),
            "film": {"type": "hdrfilm", "width": width, "height": height,
                     "rfilter": {"type": "box"}, "pixel_format": "rgba"},
            "sampler": {"type": "independent", "sample_count": args.spp},
            **sensor_medium,
        },
        "sun": sun,
        "sky": sky,
        "cloud": {
            "type": "cube",
            "to_world": T().translate(center.tolist()).scale(half.tolist()),
            "bsdf": {"type": "null"},
            "interior": {"type": "ref", "id": "cloud_medium"},
        },
    })
    image = mi.render(scene)
    if args.coverage:
        transmittance = np.array(image)[:, :, :3]
        image = mi.TensorXf(np.clip(1.0 - transmittance, 0.0, 1.0).astype(np.float32))
    mi.Bitmap(image).write(args.output)
    print(f"wrote {args.output} ({width}x{height}, {args.spp} spp, {variant})")


if __name__ == "__main__":
    main()
