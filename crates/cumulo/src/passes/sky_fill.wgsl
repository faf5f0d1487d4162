// cumulo's sky behind a host's scene (`Background::Sky` with a scene depth): the sky color
// where the scene depth has no geometry; the host's pixels elsewhere stay.

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    return vec4f(quad_corner(vertex_index), 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    if scene_distance_at(pixel.xy) < NO_SCENE {
        discard;
    }
    return to_target(vec4f(frame.sky_color.rgb, 1.0));
}
