// SPEC.md §2, the voxel cone trace toward the sun, shared by the cloud pass (per fragment) and
// the light-volume pass (per voxel). The volume's texture and sampler are group 1, bindings
// 0 and 1, in both.

@group(1) @binding(0) var volume: texture_3d<f32>;
@group(1) @binding(1) var volume_sampler: sampler;

// SPEC.md §2: step-weighted, mip-blurred count of lit voxels met toward the sun; an unlit
// voxel of the body (blue) counts as `cone_body` of a lit one.
fn cone_trace(surface: vec3f) -> f32 {
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    let uvw0 = (surface - frame.volume_min.xyz) / extent;
    // One unit of height is one voxel. At the sun itself (a sun inside the volume), trace
    // along the light's direction.
    let to_sun = frame.sun_position.xyz - surface;
    let toward_sun = select(normalize(to_sun), -frame.light_direction.xyz, dot(to_sun, to_sun) < 1e-8);
    let direction = toward_sun / f32(frame.resolution);
    var height = frame.cone_initial_height;
    var accumulated = 0.0;
    let weight = 1.0 / (f32(frame.cone_steps) * frame.cone_down_scaling);
    for (var i = 1u; i <= frame.cone_steps; i++) {
        let cone_radius = height * frame.cone_tan_half_angle;
        let lod = log2(max(1.0, 2.0 * cone_radius)) + frame.cone_lod_offset;
        let texel = textureSampleLevel(volume, volume_sampler, uvw0 + height * direction, lod);
        let lit = texel.r + frame.cone_body * texel.b;
        accumulated += lit * f32(i) * weight;
        height += cone_radius;
    }
    return accumulated;
}

