// Temporal reuse's resolve (`performance.temporal_phases`): writes the history image, one
// pixel per pixel of the clouds' image before the upsample (the target's, or
// `render_scale`'s). This frame drew one pixel of every block of k x k (its layer, one texel
// per block, history.rs); that pixel takes the layer's value. Every other pixel takes the
// history of the frames before, reprojected: the pixel's view ray, at the cloud's
// transmittance-weighted depth from this frame's layer, is projected by the previous frame's
// camera, and the history is read there, clamped to the range of this frame's 3x3 layer
// texels around the pixel (those on the pixel's own host surface), which bounds what the
// clouds' own motion and disocclusions can leave behind, and mixed with a share of this
// frame's upsampled layer. Where the previous frame's camera
// sees the point off screen, after a cut, a reset or a resize, the pixel takes the layer
// upsampled by the nearest-depth filter (layer_filter.wgsl).

struct Temporal {
    // The previous frame's camera, unjittered.
    previous_clip_from_world: mat4x4f,
    // Pixels per block side; the block pixel drawn this frame (x, y); 1 where the history
    // holds the earlier frames of this view.
    block: vec4u,
    // The share of this frame's value at the pixels it drew (1, or less where the march
    // jitters); 1 where the camera moved or the clouds changed since the previous frame
    // (clamp the history), 0 where all stands still (each pixel is redrawn within k x k
    // frames); under a moving
    // camera, the share of this frame's upsampled layer in the pixels it did not draw; unused.
    params: vec4f,
}

@group(1) @binding(0) var layer: texture_2d<f32>;
@group(1) @binding(1) var layer_depth: texture_2d<f32>;
@group(1) @binding(2) var history: texture_2d<f32>;
@group(1) @binding(3) var history_sampler: sampler;
@group(1) @binding(4) var<uniform> temporal: Temporal;

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    let uv = vec2f(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

// Where the view ray of a pixel without cloud in its neighbourhood is reprojected: the middle
// of its chord through the volume's box, or the box's centre's distance where it misses.
fn fallback_depth(ray: Ray) -> f32 {
    let span = box_span(ray.origin, ray.direction);
    if span.y > max(span.x, 0.0) {
        return 0.5 * (max(span.x, 0.0) + span.y);
    }
    return distance(ray.origin, frame.volume_center.xyz);
}

// The history at `uv` by a Catmull-Rom filter (sharper than bilinear, so that a moving camera
// does not blur the history frame after frame), from five bilinear reads (the corner taps
// of the 4x4 footprint, whose weights are small, are left out).
fn history_catmull_rom(uv: vec2f) -> vec4f {
    let size = vec2f(textureDimensions(history));
    let position = uv * size;
    let centre = floor(position - 0.5) + 0.5;
    let f = position - centre;
    let w0 = f * (-0.5 + f * (1.0 - 0.5 * f));
    let w1 = 1.0 + f * f * (-2.5 + 1.5 * f);
    let w2 = f * (0.5 + f * (2.0 - 1.5 * f));
    let w3 = f * f * (-0.5 + 0.5 * f);
    let w12 = w1 + w2;
    let middle = (centre + w2 / w12) / size;
    let before = (centre - 1.0) / size;
    let after = (centre + 2.0) / size;
    let sum = textureSampleLevel(history, history_sampler, vec2f(middle.x, before.y), 0.0) * (w12.x * w0.y)
        + textureSampleLevel(history, history_sampler, vec2f(before.x, middle.y), 0.0) * (w0.x * w12.y)
        + textureSampleLevel(history, history_sampler, middle, 0.0) * (w12.x * w12.y)
        + textureSampleLevel(history, history_sampler, vec2f(after.x, middle.y), 0.0) * (w3.x * w12.y)
        + textureSampleLevel(history, history_sampler, vec2f(middle.x, after.y), 0.0) * (w12.x * w3.y);
    let weight = w12.x * w0.y + w0.x * w12.y + w12.x * w12.y + w3.x * w12.y + w12.x * w3.y;
    return max(sum / weight, vec4f(0.0));
}

@fragment
fn fs_main(@builtin(position) position: vec4f) -> @location(0) vec4f {
    let pixel = position.xy;
    let k = temporal.block.x;
    let offset = temporal.block.yz;
    let p = vec2u(pixel);
    let kf = f32(k);
    let to_layer = vec4f(vec2f(1.0 / kf), vec2f(0.5) - (vec2f(offset) + 0.5) / kf);
    let size = vec2i(textureDimensions(layer));
    // The layer texel of this pixel's block: drawn at this pixel where the phase matches.
    let own = min(vec2i(p / k), size - 1);
    let drawn = all(p % k == offset);
    var current = filtered_layer(layer, pixel, to_layer);
    if drawn {
        current = textureLoad(layer, own, 0);
    }
    if temporal.block.w == 0u {
        return current;
    }
    // This frame's neighbourhood on the pixel's surface, and the cloud's depth there.
    let here = scene_distance_at(pixel);
    var low = vec4f(3.0e38);
    var high = vec4f(-3.0e38);
    var found = false;
    var depth_sum = 0.0;
    var coverage_sum = 0.0;
    for (var dy = -1; dy <= 1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
            let texel = clamp(own + vec2i(dx, dy), vec2i(0), size - 1);
            if frame.scene_flags.x != 0u
                && !same_surface(scene_distance_at(layer_texel_centre(texel, to_layer)), here) {
                continue;
            }
            let c = textureLoad(layer, texel, 0);
            low = min(low, c);
            high = max(high, c);
            found = true;
            let d = textureLoad(layer_depth, texel, 0);
            depth_sum += d.r;
            coverage_sum += d.a;
        }
    }
    if !found {
        return current;
    }
    var past: vec4f;
    if temporal.params.y == 0.0 {
        // A still camera at a still time: the history's own pixel, unfiltered (it is the
        // full-resolution value once drawn).
        past = textureLoad(history, vec2i(pixel), 0);
    } else {
        let ndc = pixel_ndc(pixel.xy);
        let ray = view_ray_ndc(ndc);
        var depth = fallback_depth(ray);
        if coverage_sum > 1e-3 {
            depth = depth_sum / coverage_sum;
        }
        let world = ray.origin + ray.direction * depth;
        let previous = temporal.previous_clip_from_world * vec4f(world, 1.0);
        if previous.w <= 1e-6 {
            return current;
        }
        let previous_ndc = previous.xy / previous.w;
        let uv = vec2f(previous_ndc.x * 0.5 + 0.5, 0.5 - previous_ndc.y * 0.5);
        if any(uv < vec2f(0.0)) || any(uv > vec2f(1.0)) {
            return current;
        }
        past = clamp(history_catmull_rom(uv), low, high);
        if !drawn {
            // The faster the history moves across the image, the more it is blurred by its
            // resampling and the less it is worth: the least share of this frame's layer up to
            // a block side per frame, all of it from two block sides per frame.
            let moved = length(uv * frame.viewport.xy - pixel);
            let share = mix(temporal.params.z, 1.0, saturate((moved - kf) / kf));
            past = mix(past, current, share);
        }
    }
    if drawn {
        return mix(past, current, temporal.params.x);
    }
    return past;
}
