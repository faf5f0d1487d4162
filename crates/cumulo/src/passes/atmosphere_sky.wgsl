// The sky per pixel from the atmosphere's tables (after atmosphere.wgsl and
// atmosphere_lookup.wgsl), for the passes that draw the background: group 2.

@group(2) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(2) @binding(1) var transmittance_lut: texture_2d<f32>;
@group(2) @binding(2) var sky_view_lut: texture_2d<f32>;
@group(2) @binding(3) var atmosphere_sampler: sampler;
@group(2) @binding(4) var aerial_lut: texture_3d<f32>;
@group(2) @binding(5) var shafts_lut: texture_2d<f32>;

fn atmosphere_drawn() -> bool {
    return atmosphere.eye.y > 0.5;
}

// The sky's radiance toward `direction` (unit, world): the air's light from the sky-view
// table, where the ray ends on the ground the ground's, and the night's floor.
fn atmosphere_sky(direction: vec3f) -> vec3f {
    let r = air_planet_radius() + atmosphere.eye.x;
    let sun = atmosphere.sun_direction.xyz;
    let view_level = vec2f(direction.x, direction.z);
    let sun_level = vec2f(sun.x, sun.z);
    var cos_azimuth = 1.0;
    if length(view_level) > 1e-6 && length(sun_level) > 1e-6 {
        cos_azimuth = dot(normalize(view_level), normalize(sun_level));
    }
    let azimuth = acos(clamp(cos_azimuth, -1.0, 1.0));
    let uv = air_sky_view_uv(r, clamp(direction.y, -1.0, 1.0), azimuth);
    return textureSampleLevel(sky_view_lut, atmosphere_sampler, uv, 0.0).rgb + atmosphere.night.rgb;
}

// The sky toward `direction` seen through `ndc` (the view's normalized device coordinates):
// `atmosphere_sky`, less the light the clouds' shadows take from the air along the view ray
// (the light shafts, from the aerial perspective's pass) where they are drawn.
fn atmosphere_sky_seen(ndc: vec2f, direction: vec3f) -> vec3f {
    let sky = atmosphere_sky(direction);
    if atmosphere.sun_direction.w < 0.5 {
        return sky;
    }
    let uv = vec2f(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let shadowed = textureSampleLevel(shafts_lut, atmosphere_sampler, saturate(uv), 0.0).rgb;
    return max(sky - shadowed, vec3f(0.0));
}

// The sun's disc toward `direction`: its irradiance through the air at the eye spread over
// its solid angle, darkened toward its limb (1 - u (1 - cos) of the angle from the disc's
// centre as seen on the Sun's sphere, which keeps the irradiance); 0 off the disc.
fn atmosphere_sun_disc(direction: vec3f) -> vec3f {
    let radius = atmosphere.eye.z;
    let sun = atmosphere.sun_direction.xyz;
    let cos_angle = dot(direction, sun);
    if radius <= 0.0 || cos_angle < cos(radius) {
        return vec3f(0.0);
    }
    let x = saturate(acos(clamp(cos_angle, -1.0, 1.0)) / radius);
    let u = atmosphere.sun_above_air.w;
    let profile = (1.0 - u * (1.0 - sqrt(max(1.0 - x * x, 0.0)))) / (1.0 - u / 3.0);
    let solid_angle = 2.0 * ATMOSPHERE_PI * (1.0 - cos(radius));
    let r = air_planet_radius() + atmosphere.eye.x;
    return air_sun_irradiance(r, sun.y) * profile / max(solid_angle, 1e-9);
}

// The air between the eye and a point `distance` world units along the view ray through `ndc`
// (the view's normalized device coordinates): the light it scatters toward the eye (rgb) and
// its transmittance (a); no air (0, 1) where the atmosphere or its aerial perspective is off.
// The same lookup as a host's (aerial.wgsl).
fn atmosphere_aerial(ndc: vec2f, distance: f32) -> vec4f {
    if !atmosphere_drawn() || atmosphere.night.w < 0.5 {
        return vec4f(0.0, 0.0, 0.0, 1.0);
    }
    return cumulo_aerial_at(aerial_lut, atmosphere_sampler, ndc, distance * atmosphere.radii.z);
}
