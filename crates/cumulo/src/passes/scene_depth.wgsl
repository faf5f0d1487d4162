// The host scene's depth turned into what the cloud passes compare with: the distance along
// each pixel's view ray (`view_ray_ndc`) to the scene, NO_SCENE where there is no geometry.
// One entry point per encoding (view.rs, `DepthEncoding`).

@group(1) @binding(0) var projected_depth: texture_depth_2d;
@group(1) @binding(1) var view_depth: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    // One triangle that covers the screen.
    let uv = vec2f(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

fn pixel_ndc(pixel: vec2f) -> vec2f {
    return vec2f(pixel.x * 2.0 * frame.viewport.z - 1.0, 1.0 - pixel.y * 2.0 * frame.viewport.w);
}

// A finite distance, or NO_SCENE.
fn finite_or_none(t: f32) -> f32 {
    if t >= 0.0 && t < NO_SCENE {
        return t;
    }
    return NO_SCENE;
}

// A depth buffer of the frame's projection: unprojected with its inverse. The far end's value
// (1, or 0 where `scene_flags.w` says the depth is reversed) is the cleared "no geometry".
@fragment
fn fs_projected(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let d = textureLoad(projected_depth, vec2i(pixel.xy), 0);
    let far_end = select(1.0, 0.0, frame.scene_flags.w != 0u);
    if d == far_end {
        return vec4f(NO_SCENE);
    }
    let ndc = pixel_ndc(pixel.xy);
    let p = frame.camera_world_from_clip * vec4f(ndc, d, 1.0);
    if abs(p.w) < 1e-30 {
        return vec4f(NO_SCENE);
    }
    let ray = view_ray_ndc(ndc);
    return vec4f(finite_or_none(dot(p.xyz / p.w - ray.origin, ray.direction)));
}

// Linear view depth (world units along the camera's forward axis).
@fragment
fn fs_view_depth(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let z = textureLoad(view_depth, vec2i(pixel.xy), 0).r;
    if !(z > 0.0 && z < NO_SCENE) {
        return vec4f(NO_SCENE);
    }
    let ray = view_ray_ndc(pixel_ndc(pixel.xy));
    if frame.scene_flags.y != 0u {
        return vec4f(z);
    }
    return vec4f(finite_or_none(z / max(dot(ray.direction, frame.camera_forward.xyz), 1e-6)));
}
