#!/usr/bin/env bash
# Regenerates the path-traced references of the physical-lighting test scenes
# (crates/cumulo/tests/physical/*.toml) with Mitsuba 3: export each scene's extinction grid
# with cumulo, render it with tools/mitsuba_reference.py, keep the EXRs next to the scene: the
# lit image (NAME-reference.exr) and the coverage, 1 - transmittance (NAME-coverage.exr).
# Needs: pip install mitsuba numpy (and apt-get install libllvm19 for the llvm_ad_rgb variant).
# The test suite (crates/cumulo/tests/physical.rs) compares against the committed EXRs and
# does not need Mitsuba.
set -euo pipefail
cd "$(dirname "$0")/.."
SIZE=${SIZE:-128x72}
SPP=${SPP:-512}
cargo build --release --quiet
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
# COVERAGE_ONLY=1 writes the coverage alone (the lit references kept); LIT_ONLY=1 the lit alone.
# Each scene, or the ones named: tools/physical_references.sh inside below
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=($(ls crates/cumulo/tests/physical/*.toml | xargs -n1 basename | sed 's/\.toml$//'))
for name in "${scenes[@]}"; do
    scene="crates/cumulo/tests/physical/$name.toml"
    target/release/cumulo export-density --settings "$scene" -o "$scratch/$name.f32"
    if [[ $name == vdb-* ]]; then
        # A grid from an OpenVDB file: traced from the voxels OpenVDB reads, not cumulo's grid.
        /usr/bin/python3 tools/vdb_reference.py "$scene" "$scratch/$name.f32" -o "$scratch/$name-openvdb.f32"
        mv "$scratch/$name-openvdb.f32" "$scratch/$name.f32"
        mv "$scratch/$name-openvdb.json" "$scratch/$name.json"
    fi
    [ -n "${COVERAGE_ONLY:-}" ] || python3 tools/mitsuba_reference.py "$scratch/$name.f32" \
        -o "crates/cumulo/tests/physical/$name-reference.exr" --size "$SIZE" --spp "$SPP"
    [ -n "${LIT_ONLY:-}" ] || python3 tools/mitsuba_reference.py "$scratch/$name.f32" --coverage \
        -o "crates/cumulo/tests/physical/$name-coverage.exr" --size "$SIZE" --spp "${COVERAGE_SPP:-1024}"
done
