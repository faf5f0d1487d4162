// The sky-view table (Hillaire 2020, §5.3): per texel a view ray from the eye's altitude
// (zenith angle and azimuth from the sun) and the light the air scatters into it toward the
// eye (atmosphere_scattering.wgsl).

@group(0) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(0) @binding(1) var transmittance_lut: texture_2d<f32>;
@group(0) @binding(2) var atmosphere_sampler: sampler;
@group(0) @binding(3) var multiple_lut: texture_2d<f32>;
@group(0) @binding(4) var sky_view_out: texture_storage_2d<rgba16float, write>;
@group(0) @binding(5) var multiple_ground_lut: texture_2d<f32>;

@compute @workgroup_size(8, 8)
fn build_sky_view(@builtin(global_invocation_id) id: vec3u) {
    if any(vec2f(id.xy) >= SKY_VIEW_SIZE) {
        return;
    }
    let r = air_planet_radius() + atmosphere.eye.x;
    let mu_azimuth = air_sky_view_mu_azimuth(r, (vec2f(id.xy) + 0.5) / SKY_VIEW_SIZE);
    let mu = mu_azimuth.x;
    let sin_view = sqrt(max(1.0 - mu * mu, 0.0));
    let direction = vec3f(sin_view * cos(mu_azimuth.y), mu, sin_view * sin(mu_azimuth.y));
    let mu_s = atmosphere.sun_direction.y;
    let sun = vec3f(sqrt(max(1.0 - mu_s * mu_s, 0.0)), mu_s, 0.0);
    textureStore(sky_view_out, id.xy, vec4f(air_in_scattered(r, direction, sun), 1.0));
}
