// Render scale (`performance.render_scale`): the clouds' smaller image (premultiplied color
// and coverage; paper lighting's front-to-back accumulation, or physical lighting's linear
// radiance) upsampled into the target: nearest-depth upsampling. Each pixel mixes the four
// nearest texels bilinearly where the host scene's distance at their centers all match this
// pixel's (within 5%), else takes the one texel whose scene distance is nearest to this
// pixel's: at a silhouette a pixel of the nearer surface takes the cloud computed on that
// surface, so no cloud bleeds over a nearer edge and none is missing around it.

@group(1) @binding(0) var layer: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    let uv = vec2f(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

// The layer's premultiplied color and coverage at full-resolution pixel `pixel`.
fn upsampled(pixel: vec2f) -> vec4f {
    let size = vec2i(textureDimensions(layer));
    // Layer texels per target pixel.
    let ratio = vec2f(size) * frame.viewport.zw;
    let q = pixel * ratio - 0.5;
    let base = vec2i(floor(q));
    let f = q - floor(q);
    let here = scene_distance_at(pixel);
    var sum = vec4f(0.0);
    var worst = 0.0;
    var nearest = vec4f(0.0);
    var nearest_gap = NO_SCENE;
    for (var corner = 0; corner < 4; corner++) {
        let offset = vec2i(corner & 1, corner >> 1u);
        let texel = clamp(base + offset, vec2i(0), size - 1);
        let w = select(1.0 - f.x, f.x, offset.x == 1) * select(1.0 - f.y, f.y, offset.y == 1);
        let c = textureLoad(layer, texel, 0);
        sum += w * c;
        if frame.scene_flags.x != 0u {
            // The scene's distance where the texel was computed (its center's pixel).
            let there = scene_distance_at((vec2f(texel) + 0.5) / ratio);
            let gap = abs(there - here);
            worst = max(worst, gap / max(min(there, here), 1e-3));
            if gap < nearest_gap {
                nearest_gap = gap;
                nearest = c;
            }
        }
    }
    if worst > 0.05 {
        return nearest;
    }
    return sum;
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
    let ndc = vec2f(pixel.x * 2.0 * frame.viewport.z - 1.0, 1.0 - pixel.y * 2.0 * frame.viewport.w);
    let ray = view_ray_ndc(ndc);
    return physical_output(c.rgb, 1.0 - c.a, ray.direction, scene_distance_at(pixel.xy));
}
