// Render scale (`performance.render_scale`): the clouds' smaller image (premultiplied color
// and coverage; paper lighting's front-to-back accumulation, or physical lighting's linear
// radiance, or temporal reuse's history) upsampled into the target: nearest-depth upsampling
// (layer_filter.wgsl).

@group(1) @binding(0) var layer: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    let uv = vec2f(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

// The layer's premultiplied color and coverage at full-resolution pixel `pixel`.
fn upsampled(pixel: vec2f) -> vec4f {
    // Layer texels per target pixel.
    let ratio = vec2f(textureDimensions(layer)) * frame.viewport.zw;
    return filtered_layer(layer, pixel, vec4f(ratio, 0.0, 0.0));
}

// Paper lighting: laid over the sky (or the host's image) like the composite; a straight
// layer divided by its coverage.
@fragment
fn fs_paper(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let c = upsampled(pixel.xy);
    if frame.scene_flags.z == 3u {
        if c.a <= 0.0 {
            return vec4f(0.0);
        }
        return vec4f(c.rgb / c.a, c.a);
    }
    return c;
}

// Physical lighting: the radiance and transmittance of the march, composed with the sky at
// full resolution as the full-size march composes them.
@fragment
fn fs_physical(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let c = upsampled(pixel.xy);
    let ndc = pixel_ndc(pixel.xy);
    let ray = view_ray_ndc(ndc);
    return physical_output(c.rgb, 1.0 - c.a, ndc, ray.direction, scene_distance_at(pixel.xy));
}
