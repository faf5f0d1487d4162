// SPEC.md §1, pass 2: highlight the voxels nearest the light. Every valid texel of the
// position map marks its voxel "lit", and the voxels of the 8 points one voxel away along the
// diagonals (the reference implementation's dilation, which closes holes; each point is
// voxel/√3 off along every axis, so it lands in a diagonal neighbour only when p lies near that
// corner, and otherwise in p's own voxel or a face or edge neighbour).

@group(1) @binding(1) var position_map: texture_2d<f32>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let size = textureDimensions(position_map);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let texel = textureLoad(position_map, id.xy, 0);
    if texel.a <= 0.0 {
        return;
    }
    let p = texel.xyz + frame.volume_center.xyz;
    mark_voxel(p, LIT_BITS);
    // voxel_size * normalize(±1, ±1, ±1)
    let diagonal = frame.voxel_size * inverseSqrt(3.0);
    for (var i = 0u; i < 8u; i++) {
        let signs = vec3f(
            select(-1.0, 1.0, (i & 1u) != 0u),
            select(-1.0, 1.0, (i & 2u) != 0u),
            select(-1.0, 1.0, (i & 4u) != 0u),
        );
        mark_voxel(p + signs * diagonal, LIT_BITS);
    }
}
