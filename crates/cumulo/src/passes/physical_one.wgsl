// Physical lighting's view march through one cloud (physical.wgsl): its box is the frame's
// volume, its grids the pass's inputs.

@group(1) @binding(0) var density: texture_3d<f32>;
@group(1) @binding(1) var lighting: texture_3d<f32>;
@group(1) @binding(2) var grid_sampler: sampler;

// The distances along the ray where it enters and leaves the cloud's box.
fn ray_span(eye: vec3f, direction: vec3f) -> vec2f {
    return box_span(eye, direction);
}

// The steps of a march from `start` to `span_end`: `physical_sky_top.w` per diagonal of the box.
fn march_steps(eye: vec3f, direction: vec3f, start: f32, span_end: f32) -> u32 {
    let diagonal = distance(frame.volume_min.xyz, frame.volume_max.xyz);
    return max(1u, u32(ceil((span_end - start) / diagonal * frame.physical_sky_top.w)));
}

fn medium_at(p: vec3f, direction: vec3f, cos_theta: f32) -> Medium {
    let uvw = grid_uvw(p);
    let sigma_t = textureSampleLevel(density, grid_sampler, uvw, 0.0).r;
    if sigma_t <= 1e-6 {
        return Medium(0.0, vec3f(0.0));
    }
    let res = f32(frame.physical_flags.y);
    let light = textureSampleLevel(lighting, grid_sampler, lighting_uvw(uvw, 0.0, res), 0.0);
    let sky_xy = textureSampleLevel(lighting, grid_sampler, lighting_uvw(uvw, 1.0, res), 0.0);
    return Medium(sigma_t, scattering(light, sky_xy, direction, cos_theta));
}
