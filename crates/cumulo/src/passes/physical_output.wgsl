// Physical lighting's output over the sky (after physical_common.wgsl and the atmosphere's sky,
// atmosphere_sky.wgsl): the passes that compose the clouds with the background.

// The sky behind the cloud toward `direction` through `ndc`: the atmosphere's per pixel (its
// light shafts too) and its sun's disc where it is drawn; else the gradient, and the sun's
// disc with its irradiance spread over its solid angle.
fn background(ndc: vec2f, direction: vec3f) -> vec3f {
    if atmosphere_drawn() {
        return atmosphere_sky_seen(ndc, direction) + atmosphere_sun_disc(direction);
    }
    var radiance = sky_radiance(direction);
    if frame.sun_outer_radius > 0.0 {
        let to_sun = frame.sun_position.xyz - frame.camera_position.xyz;
        let distance_to_sun = length(to_sun);
        let angular_radius = atan(frame.sun_inner_radius / max(distance_to_sun, 1e-3));
        let cos_radius = cos(angular_radius);
        if dot(direction, -frame.light_direction.xyz) >= cos_radius {
            let solid_angle = 2.0 * PI * (1.0 - cos_radius);
            radiance += frame.physical_sun.rgb / max(solid_angle, 1e-6);
        }
    }
    return radiance;
}

// The view march's result as the target gets it: `radiance` in front of the scene (or the
// box's far side) and the `transmittance` through it, along `direction` through `ndc`, with
// the host scene at distance `scene` (NO_SCENE without one).
fn physical_output(
    radiance: vec3f,
    transmittance: f32,
    ndc: vec2f,
    direction: vec3f,
    scene: f32,
) -> vec4f {
    // Blended with `One, OneMinusSrcAlpha`: over cumulo's sky (cleared to transparent black,
    // alpha 1 or 1 - T; behind a host's scene, only where it has no geometry, opaque), over
    // the host's image, or into a transparent layer.
    if frame.scene_flags.z == 0u && scene >= NO_SCENE {
        let color = radiance + transmittance * background(ndc, direction);
        if frame.physical_flags.w != 0u {
            return vec4f(color, select(1.0 - transmittance, 1.0, frame.scene_flags.x != 0u));
        }
        return vec4f(to_display(color), 1.0);
    }
    let coverage = 1.0 - transmittance;
    if frame.physical_flags.w != 0u {
        // Linear radiance is premultiplied by nature: L + T * (what lies behind).
        var straight = radiance;
        if frame.scene_flags.z == 3u {
            straight = radiance / max(coverage, 1e-6);
        }
        return vec4f(straight, coverage);
    }
    if coverage < 1e-6 {
        return vec4f(0.0);
    }
    // 8-bit: the cloud's own mean radiance tone-mapped, laid over by its coverage.
    let shown = to_display(radiance / coverage);
    if frame.scene_flags.z == 3u {
        return vec4f(shown, coverage);
    }
    return vec4f(shown * coverage, coverage);
}

