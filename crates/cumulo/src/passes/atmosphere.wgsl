// The atmosphere's medium and its tables' coordinates (atmosphere.rs, after Hillaire 2020 and
// Bruneton and Neyret 2008). Kilometres throughout. Keep `Atmosphere` in sync with
// `AtmosphereUniforms` in atmosphere.rs. The including pass declares `atmosphere`.

struct Atmosphere {
    // Rayleigh scattering per km (rgb), its scale height km (w).
    rayleigh: vec4f,
    // Mie scattering, absorption per km, scale height km, asymmetry g.
    mie: vec4f,
    // Ozone absorption per km at its densest (rgb), the layer's centre km (w).
    ozone: vec4f,
    // Ground albedo (rgb), the ozone layer's half width km (w).
    ground_albedo: vec4f,
    // The sun's irradiance above the air (rgb), limb darkening (w).
    sun_above_air: vec4f,
    // Planet radius, top radius (km), km per world unit, the ground's world y.
    radii: vec4f,
    // The eye's altitude (km), 1 where drawn, the sun disc's angular radius, the clouds'
    // altitude (km).
    eye: vec4f,
    // Toward the sun (xyz), 1 where the light shafts are drawn (w).
    sun_direction: vec4f,
    // The night's floor (rgb), 1 where the clouds are seen through the air (w).
    night: vec4f,
}

const ATMOSPHERE_PI: f32 = 3.14159265;
const TRANSMITTANCE_SIZE: vec2f = vec2f(256.0, 64.0);
const MULTIPLE_SIZE: vec2f = vec2f(64.0, 32.0);
const SKY_VIEW_SIZE: vec2f = vec2f(192.0, 108.0);
// The aerial perspective volume's size and slices: aerial.wgsl (composed before this file).

// The medium at `altitude` km: scattering of Rayleigh (rgb) and Mie (a), and the extinction.
struct AirMedium {
    rayleigh: vec3f,
    mie: f32,
    extinction: vec3f,
}

fn air_at(altitude: f32) -> AirMedium {
    let h = max(altitude, 0.0);
    let rayleigh = atmosphere.rayleigh.rgb * exp(-h / atmosphere.rayleigh.w);
    let mie_density = exp(-h / atmosphere.mie.z);
    let ozone = max(1.0 - abs(h - atmosphere.ozone.w) / atmosphere.ground_albedo.w, 0.0);
    let mie = atmosphere.mie.x * mie_density;
    let extinction = rayleigh + vec3f((atmosphere.mie.x + atmosphere.mie.y) * mie_density)
        + atmosphere.ozone.rgb * ozone;
    return AirMedium(rayleigh, mie, extinction);
}

fn air_planet_radius() -> f32 {
    return atmosphere.radii.x;
}

fn air_top_radius() -> f32 {
    return atmosphere.radii.y;
}

// The nearest distance ≥ 0 along a ray from radius `r` at cosine `mu` (with the local up) to
// the sphere of `radius`, or -1 where it misses it.
fn air_distance_to_sphere(r: f32, mu: f32, radius: f32) -> f32 {
    let discriminant = r * r * (mu * mu - 1.0) + radius * radius;
    if discriminant < 0.0 {
        return -1.0;
    }
    let root = sqrt(discriminant);
    let near = -r * mu - root;
    if near >= 0.0 {
        return near;
    }
    let far = -r * mu + root;
    return select(-1.0, far, far >= 0.0);
}

// Whether a ray from radius `r` at cosine `mu` meets the ground.
fn air_meets_ground(r: f32, mu: f32) -> bool {
    let ground = air_planet_radius();
    return mu < 0.0 && r * r * (mu * mu - 1.0) + ground * ground >= 0.0;
}

// The distance from radius `r` at cosine `mu` to the atmosphere's top (from inside it).
fn air_distance_to_top(r: f32, mu: f32) -> f32 {
    let top = air_top_radius();
    return max(-r * mu + sqrt(max(r * r * (mu * mu - 1.0) + top * top, 0.0)), 0.0);
}

// Texture coordinates of a share `x` of a table's `size` texels, from the first texel's
// centre to the last's.
fn air_texel_uv(x: vec2f, size: vec2f) -> vec2f {
    return 0.5 / size + x * (1.0 - 1.0 / size);
}

fn air_uv_share(uv: vec2f, size: vec2f) -> vec2f {
    return (uv - 0.5 / size) / (1.0 - 1.0 / size);
}

// The transmittance table's coordinates of (r, mu), a ray to the top (Bruneton 2017): x the
// distance to the top between its least and most at this radius, y the distance to the
// ground's horizon.
fn air_transmittance_uv(r: f32, mu: f32) -> vec2f {
    let ground = air_planet_radius();
    let top = air_top_radius();
    let h = sqrt(top * top - ground * ground);
    let rho = sqrt(max(r * r - ground * ground, 0.0));
    let d = air_distance_to_top(r, mu);
    let d_min = top - r;
    let d_max = rho + h;
    return air_texel_uv(vec2f((d - d_min) / max(d_max - d_min, 1e-6), rho / h), TRANSMITTANCE_SIZE);
}

// (r, mu) of the transmittance table's coordinates.
fn air_transmittance_r_mu(uv: vec2f) -> vec2f {
    let x = air_uv_share(uv, TRANSMITTANCE_SIZE);
    let ground = air_planet_radius();
    let top = air_top_radius();
    let h = sqrt(top * top - ground * ground);
    let rho = h * x.y;
    let r = sqrt(rho * rho + ground * ground);
    let d_min = top - r;
    let d_max = rho + h;
    let d = d_min + x.x * (d_max - d_min);
    var mu = 1.0;
    if d > 0.0 {
        mu = clamp((h * h - rho * rho - d * d) / (2.0 * r * d), -1.0, 1.0);
    }
    return vec2f(r, mu);
}

// The multiple scattering table's coordinates of (r, mu_s): the sun's cosine as the square root
// of its size either side of the horizon (finer at the horizon, where twilight falls off
// fastest), and the altitude, linear.
fn air_multiple_uv(r: f32, mu_s: f32) -> vec2f {
    let m = clamp(mu_s, -1.0, 1.0);
    let x = vec2f(
        0.5 + 0.5 * sign(m) * sqrt(abs(m)),
        (r - air_planet_radius()) / (air_top_radius() - air_planet_radius()),
    );
    return air_texel_uv(saturate(x), MULTIPLE_SIZE);
}

// The sun's cosine of the multiple scattering table's x (a share of its width).
fn air_multiple_mu_s(x: f32) -> f32 {
    let c = 2.0 * x - 1.0;
    return sign(c) * c * c;
}

fn air_rayleigh_phase(cos_angle: f32) -> f32 {
    return 3.0 / (16.0 * ATMOSPHERE_PI) * (1.0 + cos_angle * cos_angle);
}

fn air_mie_phase(cos_angle: f32) -> f32 {
    let g = atmosphere.mie.w;
    let denominator = 1.0 + g * g - 2.0 * g * cos_angle;
    return (1.0 - g * g) / (4.0 * ATMOSPHERE_PI * denominator * sqrt(denominator));
}

// The sky-view table's coordinates of a view ray at zenith angle cosine `view_mu` from radius
// `r` and azimuth `azimuth` (radians, 0 toward the sun, π away): the azimuth as its square root
// (finer toward the sun), the zenith angle folded about the ground's horizon, squared toward it
// on either side (finer at the horizon, where the sky changes fastest).
fn air_sky_view_uv(r: f32, view_mu: f32, azimuth: f32) -> vec2f {
    let ground = air_planet_radius();
    let horizon_cos = sqrt(max(r * r - ground * ground, 0.0)) / r;
    let beta = acos(clamp(horizon_cos, -1.0, 1.0));
    let zenith_horizon = ATMOSPHERE_PI - beta;
    let zenith = acos(clamp(view_mu, -1.0, 1.0));
    var y: f32;
    if zenith < zenith_horizon {
        y = 0.5 * (1.0 - sqrt(max(1.0 - zenith / zenith_horizon, 0.0)));
    } else {
        y = 0.5 * (1.0 + sqrt(saturate((zenith - zenith_horizon) / max(beta, 1e-6))));
    }
    let x = sqrt(saturate(azimuth / ATMOSPHERE_PI));
    return air_texel_uv(vec2f(x, y), SKY_VIEW_SIZE);
}

// The zenith angle's cosine and the azimuth of the sky-view table's coordinates.
fn air_sky_view_mu_azimuth(r: f32, uv: vec2f) -> vec2f {
    let x = air_uv_share(uv, SKY_VIEW_SIZE);
    let ground = air_planet_radius();
    let horizon_cos = sqrt(max(r * r - ground * ground, 0.0)) / r;
    let beta = acos(clamp(horizon_cos, -1.0, 1.0));
    let zenith_horizon = ATMOSPHERE_PI - beta;
    var zenith: f32;
    if x.y < 0.5 {
        let c = 1.0 - 2.0 * x.y;
        zenith = zenith_horizon * (1.0 - c * c);
    } else {
        let c = 2.0 * x.y - 1.0;
        zenith = zenith_horizon + beta * c * c;
    }
    return vec2f(cos(zenith), x.x * x.x * ATMOSPHERE_PI);
}
