// The transmittance table's look-up (after atmosphere.wgsl); the including pass declares
// `transmittance_lut` and `atmosphere_sampler`.

// The transmittance from radius `r` toward cosine `mu` to the atmosphere's top: 0 where the
// ray meets the ground (the planet's shadow).
fn air_transmittance_to_top(r: f32, mu: f32) -> vec3f {
    if air_meets_ground(r, mu) {
        return vec3f(0.0);
    }
    return textureSampleLevel(transmittance_lut, atmosphere_sampler, air_transmittance_uv(r, mu), 0.0)
        .rgb;
}

// The sun's irradiance at radius `r` where the sun stands at cosine `mu_s`, through the air.
fn air_sun_irradiance(r: f32, mu_s: f32) -> vec3f {
    return atmosphere.sun_above_air.rgb * air_transmittance_to_top(r, mu_s);
}
