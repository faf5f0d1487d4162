// The cloud's shadow map (shadow.rs, docs/INTEGRATION.md): one column per texel, from the light
// camera's square along the light's direction through the volume's box. Each texel holds the
// column's optical depth, and the light depths (distance from the light camera's plane) where
// the medium starts and ends, so that `cumulo_cloud_transmittance` (shadow.wgsl) can tell a
// point above, inside or below the cloud. Paper lighting: the volume's "inside" channel (at
// mip level 1, a soft body) times `shadows.paper_extinction`; physical lighting: its
// extinction grid.

// The volume (paper) or the extinction grid (physical).
@group(1) @binding(0) var medium: texture_3d<f32>;
@group(1) @binding(1) var medium_sampler: sampler;
@group(1) @binding(2) var shadow_map: texture_storage_2d<rgba32float, write>;

// σt at a world point.
fn shadow_extinction(p: vec3f) -> f32 {
    let uvw = grid_uvw(p);
    if frame.physical_flags.x != 0u {
        return textureSampleLevel(medium, medium_sampler, uvw, 0.0).r;
    }
    // Alpha: the inside voxels' share times their spheres' density (green times 1 for the
    // cloud's own).
    return frame.shadow_params.x * textureSampleLevel(medium, medium_sampler, uvw, 1.0).a;
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let size = u32(frame.shadow_params.z);
    if id.x >= size || id.y >= size {
        return;
    }
    let half_width = frame.light_eye.w;
    let uv = (vec2f(id.xy) + 0.5) / f32(size);
    let origin = frame.light_eye.xyz + frame.light_right.xyz * (uv.x * 2.0 - 1.0) * half_width
        + frame.light_up.xyz * (1.0 - uv.y * 2.0) * half_width;
    let direction = frame.light_direction.xyz;
    let span = box_span(origin, direction);
    let start = max(span.x, 0.0);
    var tau = 0.0;
    var first = 0.0;
    var last = 0.0;
    if span.y > start {
        let steps = u32(frame.shadow_params.y);
        let ds = (span.y - start) / f32(steps);
        var found = false;
        for (var i = 0u; i < steps; i++) {
            let t = start + (f32(i) + 0.5) * ds;
            let sigma = shadow_extinction(origin + direction * t);
            if sigma > 1e-4 {
                if !found {
                    first = t - 0.5 * ds;
                    found = true;
                }
                last = t + 0.5 * ds;
                tau += sigma * ds;
            }
        }
    }
    textureStore(shadow_map, vec2i(id.xy), vec4f(tau, first, last, 1.0));
}
