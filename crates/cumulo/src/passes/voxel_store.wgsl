// The volume's level 0 as atomics, for passes that mark voxels (voxelize, highlight).
@group(1) @binding(0) var<storage, read_write> volume_level0: array<atomic<u32>>;

fn mark_voxel(world: vec3f, bits: u32) {
    let word = voxel_word(world);
    if word >= 0 {
        atomicOr(&volume_level0[word], bits);
    }
}
