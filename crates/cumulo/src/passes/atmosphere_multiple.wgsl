// The multiple scattering table (Hillaire 2020, §5.5): per texel a point at radius r under the
// sun at cosine mu_s, the light scattered twice or more toward it, per unit of the sun's
// irradiance above the air and per unit of scattering. Over 64 directions about the point,
// the light scattered once toward it (an isotropic phase, the lit ground included) gives the
// second order L2, and the share of light a point's surroundings scatter back to it, f; every
// higher order is taken to repeat the second's transfer, so their sum is L2 / (1 - f). Two
// departures from Hillaire, each measured against the brute-force reference
// (tests/atmosphere.rs): the sunlight scattered toward the point takes Rayleigh's and Mie's own
// phases (it is one scattering from the sun); and the ground takes part in every order, as a
// scatterer of its albedo (without it the higher orders of blue came 6% to 10% short). The
// second order's share from the lit ground is kept apart (`multiple_ground_out`): it rises
// from below, and aerosols scatter it mostly onward (atmosphere_sky_view.wgsl).

@group(0) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(0) @binding(1) var transmittance_lut: texture_2d<f32>;
@group(0) @binding(2) var atmosphere_sampler: sampler;
@group(0) @binding(3) var multiple_out: texture_storage_2d<rgba16float, write>;
@group(0) @binding(4) var multiple_ground_out: texture_storage_2d<rgba16float, write>;

const MULTIPLE_DIRECTIONS: u32 = 16u;
const MULTIPLE_STEPS: u32 = 64u;

@compute @workgroup_size(8, 8)
fn build_multiple(@builtin(global_invocation_id) id: vec3u) {
    if any(vec2f(id.xy) >= MULTIPLE_SIZE) {
        return;
    }
    let x = air_uv_share((vec2f(id.xy) + 0.5) / MULTIPLE_SIZE, MULTIPLE_SIZE);
    let mu_s = air_multiple_mu_s(x.x);
    let r = mix(air_planet_radius() + 1e-3, air_top_radius() - 1e-3, x.y);
    let origin = vec3f(0.0, r, 0.0);
    let sun = vec3f(sqrt(max(1.0 - mu_s * mu_s, 0.0)), mu_s, 0.0);
    let isotropic = 1.0 / (4.0 * ATMOSPHERE_PI);
    var second = vec3f(0.0);
    var from_ground = vec3f(0.0);
    var transfer = vec3f(0.0);
    let n = MULTIPLE_DIRECTIONS;
    for (var i = 0u; i < n; i++) {
        for (var j = 0u; j < n; j++) {
            // Stratified over the sphere: cosines uniform in [-1, 1], azimuths in [0, 2π).
            let cos_theta = 1.0 - 2.0 * (f32(i) + 0.5) / f32(n);
            let phi = 2.0 * ATMOSPHERE_PI * (f32(j) + 0.5) / f32(n);
            let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
            let direction = vec3f(sin_theta * cos(phi), cos_theta, sin_theta * sin(phi));
            let mu = cos_theta;
            let cos_sun = dot(direction, sun);
            let ground = air_meets_ground(r, mu);
            var span = air_distance_to_top(r, mu);
            if ground {
                span = air_distance_to_sphere(r, mu, air_planet_radius());
            }
            let dt = span / f32(MULTIPLE_STEPS);
            var through = vec3f(1.0);
            var light = vec3f(0.0);
            var scattered = vec3f(0.0);
            for (var k = 0u; k < MULTIPLE_STEPS; k++) {
                let t = (f32(k) + 0.5) * dt;
                let p = origin + direction * t;
                let radius = length(p);
                let medium = air_at(radius - air_planet_radius());
                let scattering = medium.rayleigh + vec3f(medium.mie);
                let sun_here = air_transmittance_to_top(radius, dot(p, sun) / radius);
                let step = exp(-medium.extinction * dt);
                let weight = through * (1.0 - step) / max(medium.extinction, vec3f(1e-9));
                let once = medium.rayleigh * air_rayleigh_phase(cos_sun)
                    + vec3f(medium.mie * air_mie_phase(cos_sun));
                light += weight * once * sun_here;
                scattered += weight * scattering;
                through *= step;
            }
            if ground {
                let p = origin + direction * span;
                let up = normalize(p);
                let lit = air_transmittance_to_top(air_planet_radius(), dot(up, sun));
                let reflected = through * lit * saturate(dot(up, sun))
                    * atmosphere.ground_albedo.rgb / ATMOSPHERE_PI;
                light += reflected;
                from_ground += reflected;
                // The ground returns its albedo of an even light field, as the air returns
                // its scattering: it takes part in every higher order.
                scattered += through * atmosphere.ground_albedo.rgb;
            }
            second += light;
            transfer += scattered * isotropic * 4.0 * ATMOSPHERE_PI;
        }
    }
    let count = f32(n * n);
    second /= count;
    transfer /= count;
    textureStore(multiple_out, id.xy, vec4f(second / max(vec3f(1.0) - transfer, vec3f(1e-3)), 1.0));
    textureStore(multiple_ground_out, id.xy, vec4f(from_ground / count, 1.0));
}
