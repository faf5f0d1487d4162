// The host scene's depth turned into what the cloud passes compare with: the distance along
// each pixel's view ray (`view_ray_ndc`) to the scene, NO_SCENE where there is no geometry.
// A compute pass (an r32float storage texture is portable where an r32float render target is
// not: GL); one entry point per encoding (view.rs, `DepthEncoding`).

@group(1) @binding(0) var projected_depth: texture_depth_2d;
@group(1) @binding(1) var view_depth: texture_2d<f32>;
@group(1) @binding(2) var distance_out: texture_storage_2d<r32float, write>;

// A finite distance, or NO_SCENE.
fn finite_or_none(t: f32) -> f32 {
    if t >= 0.0 && t < NO_SCENE {
        return t;
    }
    return NO_SCENE;
}

// A depth buffer of the frame's projection: unprojected with its inverse. The far end's value
// (1, or 0 where `scene_flags.w` says the depth is reversed) is the cleared "no geometry".
fn projected_distance(pixel: vec2f, d: f32) -> f32 {
    let far_end = select(1.0, 0.0, frame.scene_flags.w != 0u);
    if d == far_end {
        return NO_SCENE;
    }
    let ndc = pixel_ndc(pixel);
    let p = frame.camera_world_from_clip * vec4f(ndc, d, 1.0);
    if abs(p.w) < 1e-30 {
        return NO_SCENE;
    }
    let ray = view_ray_ndc(ndc);
    return finite_or_none(dot(p.xyz / p.w - ray.origin, ray.direction));
}

// Whether invocation `id` is a pixel of the target.
fn in_target(id: vec3u) -> bool {
    return f32(id.x) < frame.viewport.x && f32(id.y) < frame.viewport.y;
}

@compute @workgroup_size(8, 8)
fn cs_projected(@builtin(global_invocation_id) id: vec3u) {
    if !in_target(id) {
        return;
    }
    let d = textureLoad(projected_depth, vec2i(id.xy), 0);
    let t = projected_distance(vec2f(id.xy) + 0.5, d);
    textureStore(distance_out, vec2i(id.xy), vec4f(t));
}

// Linear view depth (world units along the camera's forward axis).
fn view_depth_distance(pixel: vec2f, z: f32) -> f32 {
    if !(z > 0.0 && z < NO_SCENE) {
        return NO_SCENE;
    }
    if frame.scene_flags.y != 0u {
        return z;
    }
    let ray = view_ray_ndc(pixel_ndc(pixel));
    return finite_or_none(z / max(dot(ray.direction, frame.camera_forward.xyz), 1e-6));
}

@compute @workgroup_size(8, 8)
fn cs_view_depth(@builtin(global_invocation_id) id: vec3u) {
    if !in_target(id) {
        return;
    }
    let z = textureLoad(view_depth, vec2i(id.xy), 0).r;
    textureStore(distance_out, vec2i(id.xy), vec4f(view_depth_distance(vec2f(id.xy) + 0.5, z)));
}
