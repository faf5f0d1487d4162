// Physical lighting: helpers shared by its grid passes and its view march.

const PI: f32 = 3.14159265;

// The sky's radiance toward direction `d`: `sky_top` straight up, `sky_bottom` at the horizon
// and below.
fn sky_radiance(d: vec3f) -> vec3f {
    return mix(frame.physical_sky_bottom.rgb, frame.physical_sky_top.rgb, saturate(d.y));
}

// Where a ray enters and leaves the volume's box, as distances along it (entry > exit: a miss).
fn box_span(origin: vec3f, direction: vec3f) -> vec2f {
    return ray_box_span(frame.volume_min.xyz, frame.volume_max.xyz, origin, direction);
}

// The distances along the ray from `origin` along `direction` where it enters and leaves the
// box from `low` to `high` (entry after exit where it misses).
fn ray_box_span(low: vec3f, high: vec3f, origin: vec3f, direction: vec3f) -> vec2f {
    let inverse = 1.0 / direction;
    let a = (low - origin) * inverse;
    let b = (high - origin) * inverse;
    let near = min(a, b);
    let far = max(a, b);
    return vec2f(max(max(near.x, near.y), near.z), min(min(far.x, far.y), far.z));
}

// The grid's texture coordinates of a world point.
fn grid_uvw(world: vec3f) -> vec3f {
    return (world - frame.volume_min.xyz) / (frame.volume_max.xyz - frame.volume_min.xyz);
}

// The orders beyond the octaves (`physical.multiple_tail`): with `contribution` = (b e)^N, the
// last order's weight, their geometric sum (b e)^N / (1 - b e), times the tail's weight.
fn tail_weight(contribution: f32, embedded: f32) -> f32 {
    let ratio = frame.physical_octaves.y * embedded;
    return frame.physical_tail * contribution / max(1.0 - ratio, 0.05);
}

// The sky behind the cloud: the gradient, and the sun's disc with its irradiance spread over its
// solid angle.
fn background(direction: vec3f) -> vec3f {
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

fn aces(x: vec3f) -> vec3f {
    return saturate((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14));
}

fn linear_to_srgb(c: vec3f) -> vec3f {
    return select(1.055 * pow(c, vec3f(1.0 / 2.4)) - 0.055, c * 12.92, c <= vec3f(0.0031308));
}

// Exposure, the tone map, and the sRGB encoding where the target does not do it.
fn to_display(color: vec3f) -> vec3f {
    var mapped = color * frame.physical_sun.w;
    if frame.physical_flags.z == 0u {
        mapped = aces(mapped);
    }
    mapped = saturate(mapped);
    if frame.output_srgb == 0u {
        mapped = linear_to_srgb(mapped);
    }
    return mapped;
}

// The view march's result as the target gets it: `radiance` in front of the scene (or the
// box's far side) and the `transmittance` through it, along `direction`, with the host
// scene at distance `scene` (NO_SCENE without one).
fn physical_output(radiance: vec3f, transmittance: f32, direction: vec3f, scene: f32) -> vec4f {
    // Blended with `One, OneMinusSrcAlpha`: over cumulo's sky (cleared to transparent black,
    // alpha 1 or 1 - T; behind a host's scene, only where it has no geometry, opaque), over
    // the host's image, or into a transparent layer.
    if frame.scene_flags.z == 0u && scene >= NO_SCENE {
        let color = radiance + transmittance * background(direction);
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

// The units of the photons' fixed-point sums (physical_photons.wgsl, physical_photons_blend
// .wgsl), chosen so that a cloud of any size under a sky of any brightness fits them: track
// lengths in fluence cells (`length`, world units), launch areas in `area` (the box's three
// faces, at least its outline from any side), the moments' luminance in the larger of the
// sun's and the sky's brightest channel's radiance times 4π (`flux`).
struct PhotonUnits {
    length: f32,
    area: f32,
    flux: f32,
}

fn photon_units() -> PhotonUnits {
    let e = frame.volume_max.xyz - frame.volume_min.xyz;
    let top = frame.physical_sky_top.rgb;
    let bottom = frame.physical_sky_bottom.rgb;
    let brightest = max(max(max(top.r, top.g), top.b), max(max(bottom.r, bottom.g), bottom.b));
    let sun = dot(frame.physical_sun.rgb, vec3f(0.2126, 0.7152, 0.0722));
    return PhotonUnits(
        (e.x + e.y + e.z) / (3.0 * f32(frame.physical_photons.z)),
        e.y * e.z + e.x * e.z + e.x * e.y,
        max(max(sun, brightest * 4.0 * PI), 1e-6),
    );
}

// The photons' fixed-point units per unit of their sums, and the sums (and the estimate's
// values) each fluence cell keeps (11 used; physical_photons.wgsl lists them).
const FLUENCE_SCALE: f32 = 4096.0;
const PHOTON_SUMS_PER_CELL: u32 = 16u;

// One batch of photons (physical_photons.rs, `PhotonBatch`): photons traced, the batch's
// number since its estimate started (their seed), its weight in the estimate (1 starts it
// anew), unused.
struct PhotonBatch {
    photons: u32,
    seed: u32,
    weight: f32,
    unused: u32,
}
