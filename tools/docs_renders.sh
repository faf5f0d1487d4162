#!/usr/bin/env bash
# Renders the pictures of the README and docs/ (docs/renders/) with the release build: the
# presets at 1280x720, the figure presets in the paper's framing, the debug images, an
# animation and a screenshot of the viewer under Xvfb. Physical-lighting comparisons with the
# path tracer: tools/physical_pictures.py.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
cumulo=target/release/cumulo
out=docs/renders
for preset in default paper-fig4 paper-fig6 paper-fig7 paper-fig8 paper-fig9 paper-fig10 \
    paper-fig11 paper-fig12 cumulus-physical paper-fig11-physical; do
  $cumulo render --preset "$preset" --size 1280x720 -o "$out/$preset.png"
done
for n in 8 9 10 11 12; do
  $cumulo render --preset "paper-fig$n" --size 1280x720 --paper-framing -o "$out/paper-fig$n-framed.png"
done
for mode in position-map depth-map volume noise; do
  $cumulo render --debug "$mode" --size 1280x720 -o "$out/debug-$mode.png"
done
$cumulo render --settings docs/fig3-voxel-view.toml --debug voxels --size 1280x720 -o "$out/debug-voxels.png"
$cumulo animate --preset paper-fig9 --size 480x270 --frames 60 --fps 15 -o "$out/paper-fig9.gif"
xvfb-run -a -s "-screen 0 1400x900x24" $cumulo view --preset paper-fig12 --window-size 1280x800 \
  --exit-after-frames 3 --screenshot "$out/viewer.png"
