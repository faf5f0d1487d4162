#!/usr/bin/env bash
# Mutation testing of cumulo's CPU-side logic (issue 26; the report is in
# docs/VERIFICATION.md): cargo-mutants changes one operator or return value at a time in the
# modules below and runs their unit tests; a mutant the tests pass is "missed".
#
#   tools/mutants.sh            # every mutant: hours on 2 cores (each one is a rebuild)
#   tools/mutants.sh 0/10       # a tenth of them, spread over the modules (round-robin, shuffled)
#   tools/mutants.sh 0/10 --in-place   # faster: mutates this tree in place (use a clean worktree)
#
# Not in CI. Results go to mutants.out/ (caught.txt, missed.txt, outcomes.json).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo-mutants >/dev/null || cargo install --locked cargo-mutants
shard=${1:-0/1}
shift || true
common=(--shuffle --sharding round-robin --shard "$shard" --timeout 240 "$@")
# The library: settings validation, the field, daylight, view and camera matrices, the shadow
# lookup, the planner; against its unit tests (the GPU tests would take minutes a mutant).
cargo mutants -p cumulo "${common[@]}" \
    --file crates/cumulo/src/settings.rs --file crates/cumulo/src/field.rs \
    --file crates/cumulo/src/daylight.rs --file crates/cumulo/src/view.rs \
    --file crates/cumulo/src/shadow.rs --file crates/cumulo/src/plan.rs \
    --output mutants.out/library -- --lib || true
# The viewer's editor and camera, against the viewer's unit tests.
cargo mutants -p cumulo-viewer "${common[@]}" \
    --file crates/cumulo-viewer/src/editor.rs --file crates/cumulo-viewer/src/camera.rs \
    --output mutants.out/viewer -- --lib || true
for part in library viewer; do
    dir=mutants.out/$part/mutants.out
    caught=$(wc -l < "$dir/caught.txt")
    missed=$(wc -l < "$dir/missed.txt")
    echo "$part: $caught caught, $missed missed ($(( 100 * caught / (caught + missed) ))% of mutants caught)"
done
