// SPEC.md §1, "Mips": one level of the volume's mip chain, a 2x2x2 box filter of the level
// above, in the padded level buffer. Each texel is rgba8unorm packed in a u32 (red = lit,
// green = inside, blue = body: inside and not lit); coarser levels hold the fraction of lit,
// inside and body voxels, and alpha their mean density (the spheres', 1 for the cloud's own).
// `mark_body` fills level 0's blue channel first; the cone trace counts it as `cone_trace.body`
// of a lit voxel (SPEC.md §2).
// Keep `MipLevel` in sync with `MipLevelUniforms` in mips.rs.

struct MipLevel {
    source_offset: u32,
    source_dim: u32,
    source_row_stride: u32,
    destination_offset: u32,
    destination_dim: u32,
    destination_row_stride: u32,
    _padding: vec2u,
}

@group(0) @binding(0) var<storage, read_write> levels: array<u32>;
@group(0) @binding(1) var<uniform> level: MipLevel;

// Level 0: blue = the density byte (alpha: the sphere's density, 255 for the cloud's own) where a
// voxel is inside the body but not lit (the level's uniforms name it as the destination).
@compute @workgroup_size(4, 4, 4)
fn mark_body(@builtin(global_invocation_id) id: vec3u) {
    if any(id >= vec3u(level.destination_dim)) {
        return;
    }
    let word = level.destination_offset
        + (id.z * level.destination_dim + id.y) * level.destination_row_stride + id.x;
    let texel = levels[word];
    let lit = (texel & 0x000000ffu) != 0u;
    let inside = (texel & 0x0000ff00u) != 0u;
    let body = select(0u, (texel >> 8u) & 0x00ff0000u, inside && !lit);
    levels[word] = (texel & 0xff00ffffu) | body;
}

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3u) {
    if any(id >= vec3u(level.destination_dim)) {
        return;
    }
    var sum = vec4f(0.0);
    for (var child = 0u; child < 8u; child++) {
        let c = id * 2u + vec3u(child & 1u, (child >> 1u) & 1u, (child >> 2u) & 1u);
        let word = level.source_offset
            + (c.z * level.source_dim + c.y) * level.source_row_stride + c.x;
        sum += unpack4x8unorm(levels[word]);
    }
    let destination = level.destination_offset
        + (id.z * level.destination_dim + id.y) * level.destination_row_stride + id.x;
    levels[destination] = pack4x8unorm(sum * 0.125);
}
