// cumulo's sky where the atmosphere is drawn (its radiance per pixel, exposed and tone-mapped as
// physical lighting's clouds are), or behind a host's scene (`Background::Sky` with a scene
// depth) the sky color; only where the scene depth has no geometry: the host's pixels stay.

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    return vec4f(quad_corner(vertex_index), 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    if scene_distance_at(pixel.xy) < NO_SCENE {
        discard;
    }
    if atmosphere_drawn() {
        let ndc = pixel_ndc(pixel.xy);
        return vec4f(to_display(atmosphere_sky_seen(ndc, view_ray_ndc(ndc).direction)), 1.0);
    }
    return to_target(vec4f(frame.sky_color.rgb, 1.0));
}
