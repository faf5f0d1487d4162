// SPEC.md §2, traced once per voxel instead of once per fragment (`performance.light_volume`):
// the cone trace from every voxel's center, two voxels per invocation packed as f16 into the
// light buffer's padded rows, which the frame then copies into an `r16float` 3D texture. The
// cloud pass reads it with one trilinear lookup at the fragment's surface point.

@group(1) @binding(2) var<storage, read_write> light_words: array<u32>;

fn voxel_center(voxel: vec3u) -> vec3f {
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    return frame.volume_min.xyz + (vec3f(voxel) + 0.5) / f32(frame.resolution) * extent;
}

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let dim = frame.resolution;
    if id.x * 2u >= dim || id.y >= dim || id.z >= dim {
        return;
    }
    let even = cone_trace(voxel_center(vec3u(id.x * 2u, id.y, id.z)));
    let odd = cone_trace(voxel_center(vec3u(id.x * 2u + 1u, id.y, id.z)));
    let word = (id.z * dim + id.y) * frame.light_row_words + id.x;
    light_words[word] = pack2x16float(vec2f(even, odd));
}
