// The volume's level 0 as atomics, for passes that mark voxels (voxelize, highlight).
@group(1) @binding(0) var<storage, read_write> volume_level0: array<atomic<u32>>;

fn mark_voxel(world: vec3f, bits: u32) {
    let word = voxel_word(world);
    if word >= 0 {
        atomicOr(&volume_level0[word], bits);
    }
}

// Raises the voxel's word to `word_value` at least: the inside bits and the largest density byte
// (alpha) written, where every value written holds the inside bits and the voxel no lit ones.
fn mark_inside(world: vec3f, word_value: u32) {
    let word = voxel_word(world);
    if word >= 0 {
        atomicMax(&volume_level0[word], word_value);
    }
}
