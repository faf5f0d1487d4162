// The light the air scatters toward a point along a view ray (after atmosphere.wgsl and
// atmosphere_lookup.wgsl), for the sky-view table (atmosphere_sky_view.wgsl) and the clouds'
// ambient (atmosphere_ambient.wgsl): once from the sun (Rayleigh's and Mie's phases), more often
// from the multiple scattering table, and where the ray ends on the ground, the ground's lit
// albedo, through the air between. The including pass declares `atmosphere`,
// `transmittance_lut`, `atmosphere_sampler`, `multiple_lut` and `multiple_ground_lut`.

const SCATTERING_STEPS: u32 = 32u;

// The light scattered twice or more toward a point at radius `r` under the sun at `mu_s`, per
// unit of scattering, as scattered on by Rayleigh's (`.rayleigh`) and by Mie's (`.mie`) air
// toward `toward` (unit, the light's new direction) at the point's `up`. All of it is taken to
// be even in direction (Hillaire 2020), but for the share that rose from the lit ground: that
// light goes up as a Lambertian surface sends it, its directions' mean cosine with the up 2/3,
// so aerosols scatter it on as Henyey–Greenstein's phase of g 2/3 of theirs (the phase
// convolved with the ground's spread, to its first moment) from straight up.
struct MoreLight {
    rayleigh: vec3f,
    mie: vec3f,
}

fn air_multiple_scattering(r: f32, mu_s: f32, up: vec3f, toward: vec3f) -> MoreLight {
    let uv = air_multiple_uv(r, mu_s);
    let all = textureSampleLevel(multiple_lut, atmosphere_sampler, uv, 0.0).rgb;
    let from_ground = textureSampleLevel(multiple_ground_lut, atmosphere_sampler, uv, 0.0).rgb;
    let g = atmosphere.mie.w * 2.0 / 3.0;
    let c = dot(up, toward);
    let d = 1.0 + g * g - 2.0 * g * c;
    let onward = (1.0 - g * g) / (d * sqrt(d));
    return MoreLight(all, all + from_ground * (onward - 1.0));
}

// The air at point `p` (planet-centred, km) seen along `direction` (unit, away from the eye)
// under the sun toward `sun`: the light it scatters toward the eye per km (`source`, times the
// sun above the air) and its extinction. `phases` holds Rayleigh's and Mie's phases of the
// angle between the ray and the sun.
struct AirPoint {
    source: vec3f,
    extinction: vec3f,
    // What of the light scattered once from the sun the clouds' shadow takes (`air_point_lit`).
    shadowed: vec3f,
}

fn air_point(p: vec3f, direction: vec3f, sun: vec3f, phases: vec2f) -> AirPoint {
    return air_point_lit(p, direction, sun, phases, 1.0);
}

// `air_point` with a share `sunlit` of the sunlight reaching the point past the clouds: the
// light scattered once from the sun is scaled by it (its loss in `shadowed`); the light
// scattered more often, which comes from the whole sky, is not (Hillaire 2020, §5.5).
fn air_point_lit(p: vec3f, direction: vec3f, sun: vec3f, phases: vec2f, sunlit: f32) -> AirPoint {
    let radius = length(p);
    let medium = air_at(radius - air_planet_radius());
    let sun_mu = dot(p, sun) / radius;
    let sun_here = air_transmittance_to_top(radius, sun_mu);
    let once = (medium.rayleigh * phases.x + vec3f(medium.mie * phases.y)) * sun_here;
    let more_light = air_multiple_scattering(radius, sun_mu, p / radius, -direction);
    let more = medium.rayleigh * more_light.rayleigh + medium.mie * more_light.mie;
    let above = atmosphere.sun_above_air.rgb;
    return AirPoint((once * sunlit + more) * above, medium.extinction, once * (1.0 - sunlit) * above);
}

fn air_phases(direction: vec3f, sun: vec3f) -> vec2f {
    let cos_sun = dot(direction, sun);
    return vec2f(air_rayleigh_phase(cos_sun), air_mie_phase(cos_sun));
}

// The light scattered toward a point at radius `r` (on the y axis) along the view ray
// `direction` (unit, away from the point) under the sun toward `sun`, in the frame where the
// point's up is y: 0 for a ray from space that misses the air.
fn air_in_scattered(r: f32, direction: vec3f, sun: vec3f) -> vec3f {
    let mu = direction.y;
    var origin = vec3f(0.0, r, 0.0);
    // From space, the ray starts where it enters the air.
    if r > air_top_radius() {
        let entry = air_distance_to_sphere(r, mu, air_top_radius());
        if entry < 0.0 {
            return vec3f(0.0);
        }
        origin += direction * entry;
    }
    let start_r = length(origin);
    let start_mu = dot(origin, direction) / start_r;
    let ground = air_meets_ground(start_r, start_mu);
    var span = air_distance_to_top(start_r, start_mu);
    if ground {
        span = air_distance_to_sphere(start_r, start_mu, air_planet_radius());
    }
    let phases = air_phases(direction, sun);
    var through = vec3f(1.0);
    var light = vec3f(0.0);
    let n = f32(SCATTERING_STEPS);
    for (var k = 0u; k < SCATTERING_STEPS; k++) {
        // Steps growing with the square of the distance: finer near the eye, where the air is
        // densest along a level ray.
        let t0 = span * (f32(k) / n) * (f32(k) / n);
        let t1 = span * (f32(k + 1u) / n) * (f32(k + 1u) / n);
        let dt = t1 - t0;
        let air = air_point(origin + direction * (0.5 * (t0 + t1)), direction, sun, phases);
        let step = exp(-air.extinction * dt);
        light += through * air.source * (1.0 - step) / max(air.extinction, vec3f(1e-9));
        through *= step;
    }
    if ground {
        let p = origin + direction * span;
        let up = normalize(p);
        let lit = air_transmittance_to_top(air_planet_radius(), dot(up, sun));
        light += through * atmosphere.sun_above_air.rgb * lit * saturate(dot(up, sun))
            * atmosphere.ground_albedo.rgb / ATMOSPHERE_PI;
    }
    return light;
}
