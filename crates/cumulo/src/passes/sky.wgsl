// SPEC.md §0, "Sun": a camera-facing disc, solid inner color inside the inner radius, then a
// fade to the outer color with alpha 1 - t out to the outer radius. The sky itself is the
// clear color of the pass.

struct VertexOutput {
    @builtin(position) clip: vec4f,
    // Distance from the disc center in world units, per axis of the quad.
    @location(0) offset: vec2f,
}

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> VertexOutput {
    let corner = quad_corner(vertex_index);
    let radius = frame.sun_outer_radius;
    let world = frame.sun_position.xyz
        + radius * (frame.camera_right.xyz * corner.x + frame.camera_up.xyz * corner.y);
    var out: VertexOutput;
    out.clip = frame.camera_clip_from_world * vec4f(world, 1.0);
    out.offset = corner * radius;
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4f {
    if scene_distance_at(in.clip.xy) < NO_SCENE {
        discard;
    }
    let r = length(in.offset);
    if r <= frame.sun_inner_radius {
        return to_target(vec4f(frame.sun_inner_color.rgb, 1.0));
    }
    let fade = frame.sun_outer_radius - frame.sun_inner_radius;
    let t = (r - frame.sun_inner_radius) / max(fade, 1e-6);
    if t >= 1.0 {
        discard;
    }
    let color = mix(frame.sun_inner_color.rgb, frame.sun_outer_color.rgb, t);
    return to_target(vec4f(color, 1.0 - t));
}
