#!/usr/bin/env python3
"""The sky pictures of docs/SKY.md: each sky preset at 1280x720 (docs/renders/sky-NAME.png,
`cumulo render --preset NAME`), a contact sheet of them (docs/renders/sky-presets.png), and
each whole-sky test scene (crates/cumulo/tests/physical/sky-*.toml) next to its committed
path-traced reference, both tone-mapped alike (docs/renders/sky-vs-path-tracer.png).

    cargo build --release -p cumulo-app
    python3 tools/sky_pictures.py   # needs numpy, Pillow and Mitsuba 3 (pip) to read the EXRs

SKIP_PRESETS=1 makes the path-tracer comparison alone; PRESETS=a,b renders those presets only
(the sheet takes the others' pictures as they are in docs/renders).
"""

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parent.parent
CUMULO = ROOT / "target/release/cumulo"
RENDERS = ROOT / "docs/renders"
SCENES = ROOT / "crates/cumulo/tests/physical"
PRESETS = ["scattered-cumulus", "fair-weather", "stratocumulus-deck", "towering-cumulus",
           "overcast", "sunset", "valley-sky"]
SKY_SCENES = ["sky-high-sun", "sky-low-sun-behind", "sky-low-sun-ahead", "sky-deck-below"]


def labelled(image, text):
    image = image.convert("RGB")
    draw = ImageDraw.Draw(image)
    draw.rectangle([0, 0, 8 + 7 * len(text), 16], fill=(0, 0, 0))
    draw.text((4, 2), text, fill=(255, 255, 255))
    return image


def sheet(images, columns):
    w, h = images[0].size
    rows = (len(images) + columns - 1) // columns
    out = Image.new("RGB", (w * columns, h * rows))
    for i, image in enumerate(images):
        out.paste(image, ((i % columns) * w, (i // columns) * h))
    return out


def read_exr(path):
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    return np.array(mi.Bitmap(str(path)))[..., :3]


def display(linear, exposure=0.6):
    """Both images alike: exposure, Reinhard, sRGB-ish gamma."""
    x = linear * exposure
    x = x / (1.0 + x)
    return Image.fromarray((np.clip(x, 0.0, 1.0) ** (1 / 2.2) * 255).astype(np.uint8))


def main():
    if not CUMULO.exists():
        sys.exit(f"{CUMULO} is missing: cargo build --release -p cumulo-app")
    if not os.environ.get("SKIP_PRESETS"):
        shots = []
        chosen = os.environ.get("PRESETS")
        chosen = chosen.split(",") if chosen else PRESETS
        for name in chosen:
            if name not in PRESETS:
                sys.exit(f"PRESETS: {name!r} is not a sky preset ({', '.join(PRESETS)})")
        for name in PRESETS:
            path = RENDERS / f"sky-{name}.png"
            if name in chosen:
                subprocess.run([str(CUMULO), "render", "--preset", name, "--size", "1280x720",
                                "-o", str(path)], check=True)
            shots.append(labelled(Image.open(path).resize((640, 360), Image.LANCZOS), name))
        sheet(shots, 2).save(RENDERS / "sky-presets.png")
    pairs = []
    with tempfile.TemporaryDirectory() as scratch:
        for name in SKY_SCENES:
            reference = SCENES / f"{name}-reference.exr"
            if not reference.exists():
                print(f"{name}: no reference yet, left out", file=sys.stderr)
                continue
            ours = Path(scratch) / f"{name}.exr"
            subprocess.run([str(CUMULO), "render", "--settings", str(SCENES / f"{name}.toml"),
                            "--size", "128x72", "-o", str(ours)], check=True)
            big = lambda image: image.resize((384, 216), Image.NEAREST)
            pairs.append(labelled(big(display(read_exr(ours))), f"{name}: cumulo"))
            pairs.append(labelled(big(display(read_exr(reference))), "Mitsuba 3"))
    if pairs:
        sheet(pairs, 2).save(RENDERS / "sky-vs-path-tracer.png")


if __name__ == "__main__":
    main()
