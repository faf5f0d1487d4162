// Physical lighting: helpers shared by its grid passes and its view march.

const PI: f32 = 3.14159265;

// The sky's radiance toward direction `d`: `sky_top` straight up, `sky_bottom` at the horizon
// and below.
fn sky_radiance(d: vec3f) -> vec3f {
    return mix(frame.physical_sky_bottom.rgb, frame.physical_sky_top.rgb, saturate(d.y));
}

// Where a ray enters and leaves the volume's box, as distances along it (entry > exit: a miss).
fn box_span(origin: vec3f, direction: vec3f) -> vec2f {
    let inverse = 1.0 / direction;
    let a = (frame.volume_min.xyz - origin) * inverse;
    let b = (frame.volume_max.xyz - origin) * inverse;
    let near = min(a, b);
    let far = max(a, b);
    return vec2f(max(max(near.x, near.y), near.z), min(min(far.x, far.y), far.z));
}

// The grid's texture coordinates of a world point.
fn grid_uvw(world: vec3f) -> vec3f {
    return (world - frame.volume_min.xyz) / (frame.volume_max.xyz - frame.volume_min.xyz);
}

// The orders beyond the octaves (`physical.multiple_tail`): with `contribution` = (b e)^N, the
// last order's weight, their geometric sum (b e)^N / (1 - b e), times the tail's weight.
fn tail_weight(contribution: f32, embedded: f32) -> f32 {
    let ratio = frame.physical_octaves.y * embedded;
    return frame.physical_tail * contribution / max(1.0 - ratio, 0.05);
}
