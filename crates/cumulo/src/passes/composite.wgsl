// `performance.early_termination`: the front-to-back accumulation image (premultiplied) laid
// over the sky already in the target, with `One, OneMinusSrcAlpha` blending. The result is the
// back-to-front blend of the same billboards over the same sky.

@group(0) @binding(0) var accumulation: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    // One triangle that covers the screen.
    let uv = vec2f(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    return textureLoad(accumulation, vec2i(pixel.xy), 0);
}

// A transparent layer of straight alpha: the accumulated colour divided by its coverage.
@fragment
fn fs_straight(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let c = textureLoad(accumulation, vec2i(pixel.xy), 0);
    if c.a <= 0.0 {
        return vec4f(0.0);
    }
    return vec4f(c.rgb / c.a, c.a);
}
