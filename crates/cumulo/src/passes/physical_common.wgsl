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

fn aces(x: vec3f) -> vec3f {
    return saturate((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14));
}

fn linear_to_srgb(c: vec3f) -> vec3f {
    return select(1.055 * pow(c, vec3f(1.0 / 2.4)) - 0.055, c * 12.92, c <= vec3f(0.0031308));
}

// Exposure and the tone map: radiance to display-linear light in [0, 1].
fn exposed(color: vec3f) -> vec3f {
    var mapped = color * frame.physical_sun.w;
    if frame.physical_flags.z == 0u {
        mapped = aces(mapped);
    }
    return saturate(mapped);
}

// Exposure, the tone map, and the sRGB encoding where the target does not do it.
fn to_display(color: vec3f) -> vec3f {
    var mapped = exposed(color);
    if frame.output_srgb == 0u {
        mapped = linear_to_srgb(mapped);
    }
    return mapped;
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
// anew), the cloud's slot (its record of the light it scatters, cloud_light.rs), the photons
// that trace that record, unused ×3.
struct PhotonBatch {
    photons: u32,
    seed: u32,
    weight: f32,
    slot: u32,
    appearance: u32,
    unused0: u32,
    unused1: u32,
    unused2: u32,
}
