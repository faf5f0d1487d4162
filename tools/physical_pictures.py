#!/usr/bin/env python3
"""The pictures of docs/PHYSICAL.md: for each physical reference scene, cumulo's linear image and
the path tracer's, both tone-mapped with the same ACES exposure, and the relative luminance error
(red: cumulo brighter, blue: darker; full intensity = 25%), side by side.

    pip install numpy pillow openexr
    python3 tools/physical_pictures.py            # every scene of crates/cumulo/tests/physical
    python3 tools/physical_pictures.py inside     # one scene
"""

import pathlib
import subprocess
import sys
import tempfile

import numpy as np
import OpenEXR
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCENES = ROOT / "crates/cumulo/tests/physical"
OUT = ROOT / "docs/renders"


def read_exr(path):
    channels = OpenEXR.File(str(path)).channels()
    for name in ("RGBA", "RGB"):
        if name in channels:
            return channels[name].pixels[:, :, :3].astype(np.float64)
    return np.dstack([channels[c].pixels for c in "RGB"]).astype(np.float64)


def tone_map(rgb):
    x = rgb
    y = np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)
    srgb = np.where(y <= 0.0031308, 12.92 * y, 1.055 * y ** (1 / 2.4) - 0.055)
    return (srgb * 255).round().astype(np.uint8)


def luminance(rgb):
    return 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]


def picture(name, cumulo):
    reference = read_exr(SCENES / f"{name}-reference.exr")
    height, width = reference.shape[:2]
    with tempfile.TemporaryDirectory() as scratch:
        ours_path = pathlib.Path(scratch) / "ours.exr"
        subprocess.run(
            [cumulo, "render", "--settings", str(SCENES / f"{name}.toml"),
             "--size", f"{width}x{height}", "-o", str(ours_path)],
            check=True, stdout=subprocess.DEVNULL)
        ours = read_exr(ours_path)
    error = (luminance(ours) - luminance(reference)) / np.maximum(luminance(reference), 1e-6)
    strength = np.clip(np.abs(error) / 0.25, 0.0, 1.0)
    error_map = np.zeros_like(ours)
    error_map[..., 0] = np.where(error > 0, strength, 0.0)
    error_map[..., 2] = np.where(error < 0, strength, 0.0)
    row = np.concatenate(
        [tone_map(ours), tone_map(reference), (error_map * 255).astype(np.uint8)], axis=1)
    image = Image.fromarray(row).resize((row.shape[1] * 2, row.shape[0] * 2), Image.NEAREST)
    path = OUT / f"physical-{name}.png"
    image.save(path, optimize=True)
    print(f"wrote {path.relative_to(ROOT)}")


def main():
    cumulo = str(ROOT / "target/release/cumulo")
    names = sys.argv[1:] or sorted(
        p.stem for p in SCENES.glob("*.toml") if (SCENES / f"{p.stem}-reference.exr").exists())
    for name in names:
        picture(name, cumulo)


if __name__ == "__main__":
    main()
