// Physical lighting's view march through one cloud (physical.wgsl): its box is the frame's
// volume, its grids the pass's inputs.

@group(1) @binding(0) var density: texture_3d<f32>;
@group(1) @binding(1) var lighting: texture_3d<f32>;
@group(1) @binding(2) var grid_sampler: sampler;

// The ray from `eye` along `direction` through the box, into `g`. The march ends at the box's
// far side or at the host's `scene`, whichever is nearer. Its steps (`physical_sky_top.w` per
// diagonal of the box) are spread over the box's whole span and the one the scene cuts is
// shortened, so that a scene behind the cloud leaves every step in front of it where it was.
fn gather_ray(g: ptr<function, Gathered>, eye: vec3f, direction: vec3f, scene: f32, within: f32) {
    let span = box_span(eye, direction);
    let end = min(span.y, scene);
    let start = max(span.x, 0.0);
    if end <= start {
        return;
    }
    let diagonal = distance(frame.volume_min.xyz, frame.volume_max.xyz);
    let steps = max(1u, u32(ceil((span.y - start) / diagonal * frame.physical_sky_top.w)));
    let whole_step = (span.y - start) / f32(steps);
    // Light travels along light_direction; it reaches the eye scattered by θ.
    let cos_theta = dot(frame.light_direction.xyz, -direction);
    for (var i = 0u; i < steps; i++) {
        let step_start = start + f32(i) * whole_step;
        if step_start >= end {
            break;
        }
        let ds = min(whole_step, end - step_start);
        let distance = step_start + within * ds;
        let medium = medium_at(eye + direction * distance, direction, cos_theta);
        if medium.sigma_t <= 1e-6 {
            continue;
        }
        if gather(g, medium, ds, distance) {
            break;
        }
    }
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
