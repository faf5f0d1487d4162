// Physical lighting, step 2b (docs/PHYSICAL.md, `physical.multiple = "photons"`): the orders
// of scattering above the first, computed. A batch of photons from the sun and from the sky
// is traced through the extinction grid; each adds its track length, times the power it still
// carries, to the cells of a fluence grid it crosses (a track-length estimator of the fluence
// φ). The sun's photons add only after their first collision (their light before it is the
// view march's exact single scattering), and enter dimmed by the other clouds between the box
// and the sun (sky_shadow.rs); the sky's add from the start, so the grid holds the sky's
// single scattering too. Photons enter where the box's outline, seen along their direction,
// is: none is wasted on a miss. Each cell keeps 16 fixed-point sums (atomics, in the units of
// `photon_units`): the sun's track length (times the power left); the sky's, split between
// its colour toward the horizon and its colour straight up (the sky's radiance mixes the two
// by the height of where a photon comes from; times 4π); the net flux's luminance along x, y,
// z (the radiance's first moment); its second moment's xx, yy, xy, xz, yz (zz is the
// luminance's fluence less xx and yy); five unused. A photon gathers its track while it stays
// in a cell and adds it once on leaving.

@group(1) @binding(0) var density: texture_3d<f32>;
@group(1) @binding(1) var density_sampler: sampler;
@group(1) @binding(2) var<storage, read_write> fluence: array<atomic<i32>>;
// The other clouds' optical depth toward the sun over the light square (sky_shadow.rs).
@group(1) @binding(3) var entry_light: texture_2d<f32>;
@group(1) @binding(4) var<uniform> batch: PhotonBatch;
// The light the sky's clouds scatter, one record a slot (cloud_light.rs), and the clouds this
// frame draws with one.
@group(2) @binding(0) var<storage, read_write> cloud_light: array<atomic<i32>>;
@group(2) @binding(1) var<storage, read> neighbours: Neighbours;

const LUMINANCE: vec3f = vec3f(0.2126, 0.7152, 0.0722);
const PHOTONS_PER_GROUP: u32 = 64u;
const MAX_COLLISIONS: u32 = 512u;
const NO_CELL: u32 = 0xffffffffu;

// A cloud's record of the light it scatters (cloud_light.rs, `RECORD_SUMS` i32 a slot): per
// direction bin (light_bin), the luminance its photons from the sun (LIGHT_SUN) and from the
// sky (LIGHT_SKY) carry out after a collision, its sky photons' weight (their outline:
// LIGHT_AREA), the weight of those that leave it untouched (LIGHT_THROUGH), their count
// (LIGHT_COUNT, whole); the sums' flux unit (LIGHT_FLUX, f32 bits). Fixed point in LIGHT_SCALE.
const LIGHT_SUN: u32 = 0u;
const LIGHT_SKY: u32 = 6u;
const LIGHT_THROUGH: u32 = 12u;
const LIGHT_AREA: u32 = 18u;
const LIGHT_COUNT: u32 = 24u;
const LIGHT_FLUX: u32 = 30u;
const LIGHT_RECORD_SUMS: u32 = 32u;
const LIGHT_SCALE: f32 = 8192.0;

// The clouds whose light another's photons may meet: each box in world units, its slot in
// `low.w`.
struct Neighbour {
    low: vec4f,
    high: vec4f,
}

struct Neighbours {
    count: u32,
    unused0: u32,
    unused1: u32,
    unused2: u32,
    clouds: array<Neighbour>,
}

fn light_record(slot: u32) -> u32 {
    return slot * LIGHT_RECORD_SUMS;
}

// The bin of a direction: the cube's face it points through (+x, -x, +y, -y, +z, -z), each
// 4π / 6 of the sphere.
fn light_bin(d: vec3f) -> u32 {
    let a = abs(d);
    var axis = 2u;
    if a.x >= a.y && a.x >= a.z {
        axis = 0u;
    } else if a.y >= a.z {
        axis = 1u;
    }
    return axis * 2u + u32(d[axis] < 0.0);
}

// A PCG hash step (O'Neill 2014, as in Jarzynski and Olano 2020).
fn pcg(state: ptr<function, u32>) -> f32 {
    *state = *state * 747796405u + 2891336453u;
    var word = ((*state >> ((*state >> 28u) + 4u)) ^ *state) * 277803737u;
    word = (word >> 22u) ^ word;
    return f32(word >> 8u) / 16777216.0;
}

// The PCG hash of a word (Jarzynski and Olano 2020).
fn hash_u32(value: u32) -> u32 {
    let state = value * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

fn sigma_at(p: vec3f) -> f32 {
    return textureSampleLevel(density, density_sampler, grid_uvw(p), 0.0).r;
}

fn inside_box(p: vec3f) -> bool {
    return all(p >= frame.volume_min.xyz) && all(p <= frame.volume_max.xyz);
}

// A unit vector orthogonal to `d`, and a third completing the basis.
fn basis(d: vec3f) -> mat2x3f {
    let helper = select(vec3f(0.0, 1.0, 0.0), vec3f(1.0, 0.0, 0.0), abs(d.x) < 0.9);
    let t1 = normalize(cross(d, helper));
    return mat2x3f(t1, cross(d, t1));
}

// A direction scattered from `d` by the two Henyey–Greenstein lobes.
fn scatter(d: vec3f, rng: ptr<function, u32>) -> vec3f {
    let g = select(frame.physical_phase.y, frame.physical_phase.x, pcg(rng) < frame.physical_phase.z);
    let xi = pcg(rng);
    var cos_theta = 2.0 * xi - 1.0;
    if abs(g) >= 1e-3 {
        let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * xi);
        cos_theta = clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
    }
    let sin_theta = sqrt(max(0.0, 1.0 - cos_theta * cos_theta));
    let phi = 2.0 * PI * pcg(rng);
    let b = basis(d);
    return normalize(d * cos_theta + b[0] * (sin_theta * cos(phi)) + b[1] * (sin_theta * sin(phi)));
}

// A point where a photon along `d` enters the box, even over the box's outline seen along `d`
// (a face facing it, picked by its share of the outline), and the outline's area (w).
fn entry_point(d: vec3f, rng: ptr<function, u32>) -> vec4f {
    let low = frame.volume_min.xyz;
    let high = frame.volume_max.xyz;
    let e = high - low;
    let shares = abs(d) * vec3f(e.y * e.z, e.x * e.z, e.x * e.y);
    let outline = shares.x + shares.y + shares.z;
    let pick = pcg(rng) * outline;
    var axis = 2u;
    if pick < shares.x {
        axis = 0u;
    } else if pick < shares.x + shares.y {
        axis = 1u;
    }
    var p = low + vec3f(pcg(rng), pcg(rng), pcg(rng)) * e;
    p[axis] = select(high[axis], low[axis], d[axis] > 0.0);
    return vec4f(p, outline);
}

// Adds `value` to sum `k` of `cell`, rounded at random so that small tracks add up unbiased.
fn deposit(cell: u32, k: u32, value: f32, rng: ptr<function, u32>) {
    let scaled = value * FLUENCE_SCALE;
    let whole = floor(scaled);
    let rounded = i32(whole) + i32(pcg(rng) < scaled - whole);
    if rounded != 0 {
        atomicAdd(&fluence[cell * PHOTON_SUMS_PER_CELL + k], rounded);
    }
}

// The track gathered in one cell: its length times the power carried (`track`, in the sums'
// units), the same along the direction (`flux`), and along its products (`square`: xx, yy,
// zz, of which zz is not kept; `cross_terms`: xy, xz, yz).
struct Gathered {
    cell: u32,
    track: f32,
    flux: vec3f,
    square: vec3f,
    cross_terms: vec3f,
}

// Adds a cell's gathered track to its sums: `sun` of it to the sun's (light in the sun's
// colour, per unit of its irradiance), `sky` of it to the sky's, split by `up` (the share of
// the sky's colour straight up in the photon's), and the moments times `luminance`.
fn flush(g: Gathered, sun: f32, sky: f32, up: f32, luminance: f32, rng: ptr<function, u32>) {
    if g.cell == NO_CELL {
        return;
    }
    if sun != 0.0 {
        deposit(g.cell, 0u, g.track * sun, rng);
    }
    if sky != 0.0 {
        deposit(g.cell, 1u, g.track * sky * (1.0 - up), rng);
        deposit(g.cell, 2u, g.track * sky * up, rng);
    }
    let flux = g.flux * luminance;
    deposit(g.cell, 3u, flux.x, rng);
    deposit(g.cell, 4u, flux.y, rng);
    deposit(g.cell, 5u, flux.z, rng);
    let square = g.square * luminance;
    let cross_terms = g.cross_terms * luminance;
    deposit(g.cell, 6u, square.x, rng);
    deposit(g.cell, 7u, square.y, rng);
    deposit(g.cell, 8u, cross_terms.x, rng);
    deposit(g.cell, 9u, cross_terms.y, rng);
    deposit(g.cell, 10u, cross_terms.z, rng);
}

// The estimate: photons from the sun and the sky (and from the other clouds, where a sky
// photon's way back meets one) traced into the fluence sums.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let photon = id.x + id.y * groups.x * PHOTONS_PER_GROUP;
    if photon < batch.photons {
        trace(photon, batch.seed, false);
    }
}

// The cloud's record of the light it scatters (cloud_light.rs), for the other clouds'
// estimates: `batch.appearance` photons, traced as the estimate's but adding to the record
// alone, and lit by the sun and the sky only.
@compute @workgroup_size(64)
fn appearance(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let photon = id.x + id.y * groups.x * PHOTONS_PER_GROUP;
    if photon == 0u {
        atomicStore(&cloud_light[light_record(batch.slot) + LIGHT_FLUX], bitcast<i32>(photon_units().flux));
    }
    if photon < batch.appearance {
        trace(photon, batch.seed ^ 0x9e3779b9u, true);
    }
}

// Photon `photon` of a batch of seed `seed`: into the fluence sums, or (`appearance`) into
// the cloud's record of the light it scatters.
fn trace(photon: u32, seed: u32, appearance: bool) {
    // Each photon's stream starts at a hash of its number and the batch's seed: streams from
    // consecutive numbers through the same affine step would be affine images of each other.
    var rng = hash_u32(hash_u32(photon) ^ (seed * 2654435761u));
    let from_sun = photon % 2u == 0u;
    let units = photon_units();
    var direction = frame.light_direction.xyz;
    // The sky's photons carry its radiance toward where they come from, times 4π (their
    // directions are drawn evenly over the sphere): `up` of its colour straight up, the rest
    // of its colour toward the horizon.
    var up = 0.0;
    var luminance = dot(frame.physical_sun.rgb, LUMINANCE) / units.flux;
    // The shares of the photon's track in the sun's sums and in the sky's.
    var sun_share = 1.0;
    var sky_share = 0.0;
    if !from_sun {
        let z = 2.0 * pcg(&rng) - 1.0;
        let a = 2.0 * PI * pcg(&rng);
        let s = sqrt(max(0.0, 1.0 - z * z));
        direction = vec3f(s * cos(a), s * sin(a), z);
        up = saturate(-direction.y);
        luminance = dot(sky_radiance(-direction), LUMINANCE) * 4.0 * PI / units.flux;
        sun_share = 0.0;
        sky_share = 1.0;
    }
    let entry = entry_point(direction, &rng);
    // Each photon stands for its share of the light through the outline, in the area's unit;
    // the sun's dimmed by the clouds between.
    var weight = entry.w / units.area;
    if from_sun {
        weight *= exp(-between_clouds_depth(entry_light, density_sampler, entry.xyz));
    }
    let bin = light_bin(direction);
    let record = light_record(batch.slot);
    if appearance && !from_sun {
        atomicAdd(&cloud_light[record + LIGHT_COUNT + bin], 1);
        add_light(record + LIGHT_AREA + bin, weight, &rng);
    }
    if !appearance && !from_sun {
        // Where the way back meets another cloud, its light in place of the sky's behind it.
        let seen = light_from_clouds(entry.xyz, direction);
        let sky = max(dot(sky_radiance(-direction), LUMINANCE), 1e-9);
        let sun = max(dot(frame.physical_sun.rgb, LUMINANCE), 1e-9);
        sky_share = seen.x + seen.z / sky;
        sun_share = seen.y * 4.0 * PI / sun;
        luminance = (seen.x * sky + seen.y + seen.z) * 4.0 * PI / units.flux;
    }
    let res = f32(frame.physical_photons.z);
    let cells = frame.physical_photons.z;
    let step = 0.5 * (frame.volume_max.x - frame.volume_min.x) / f32(frame.physical_flags.y);
    let albedo = frame.physical_medium.y;
    var at = entry.xyz + direction * 1e-4;
    var d = direction;
    var survived = 1.0;
    var scattered = false;
    var gathered = Gathered(NO_CELL, 0.0, vec3f(0.0), vec3f(0.0), vec3f(0.0));
    var sigma = sigma_at(at);
    // At most as many collisions as the path-traced references follow (512), which bounds a
    // photon's work where the albedo is 1 and nothing roulettes it.
    for (var bounce = 0u; bounce < MAX_COLLISIONS; bounce++) {
        // A free flight, its track added to the cells it crosses.
        let target_depth = -log(max(1.0 - pcg(&rng), 1e-7));
        var tau = 0.0;
        var t = 0.0;
        var before = sigma;
        var collided = false;
        for (var s = 0u; s < 100000u; s++) {
            let q = at + d * (t + step);
            let out = !inside_box(q);
            var now = 0.0;
            if !out {
                now = sigma_at(q);
            }
            let add = 0.5 * (before + now) * step;
            var length = step;
            let hit = !out && tau + add >= target_depth;
            if hit {
                length = (target_depth - tau) / max(add, 1e-9) * step;
            }
            if !appearance && (scattered || !from_sun) {
                let uvw = grid_uvw(at + d * (t + 0.5 * length));
                if all(uvw >= vec3f(0.0)) && all(uvw < vec3f(1.0)) {
                    let c = min(vec3u(uvw * res), vec3u(cells - 1u));
                    let cell = (c.z * cells + c.y) * cells + c.x;
                    if cell != gathered.cell {
                        flush(gathered, sun_share, sky_share, up, luminance, &rng);
                        gathered = Gathered(cell, 0.0, vec3f(0.0), vec3f(0.0), vec3f(0.0));
                    }
                    let track = weight * length / units.length;
                    gathered.track += track;
                    gathered.flux += d * track;
                    gathered.square += d * d * track;
                    gathered.cross_terms += vec3f(d.x * d.y, d.x * d.z, d.y * d.z) * track;
                }
            }
            if hit {
                at = at + d * (t + length);
                // The extinction at the collision, along the step's line.
                sigma = sigma_at(at);
                collided = true;
                break;
            }
            if out {
                break;
            }
            tau += add;
            t += step;
            before = now;
        }
        if !collided {
            // Out of the box: the light it carries out, scattered or not, for the record.
            if appearance {
                let out_bin = light_bin(d);
                if scattered {
                    let k = select(LIGHT_SKY, LIGHT_SUN, from_sun);
                    add_light(record + k + out_bin, weight * luminance, &rng);
                } else if !from_sun {
                    add_light(record + LIGHT_THROUGH + out_bin, weight, &rng);
                }
            }
            break;
        }
        weight *= albedo;
        scattered = true;
        // Russian roulette on the throughput: a photon goes on while it carries much of its
        // power, as deep in a dense cloud it must.
        let throughput = pow(albedo, f32(bounce + 1u)) * survived;
        if throughput < 0.5 {
            let q = throughput / 0.5;
            if pcg(&rng) > q {
                break;
            }
            weight /= q;
            survived /= q;
        }
        d = scatter(d, &rng);
    }
    if !appearance {
        flush(gathered, sun_share, sky_share, up, luminance, &rng);
    }
}

// The light a sky photon of this cloud travelling along `d` from the box's point `p` brings,
// looking back along it: where that way meets another cloud's box first (the nearest of the
// frame's clouds with a record, this one aside), the share of the sky behind that the cloud
// lets through (x), and the luminance it scatters along `d` from its sun's light (y) and its
// sky's (z), each the mean over its outline seen along `d` (cloud_light.rs); else (1, 0, 0).
fn light_from_clouds(p: vec3f, d: vec3f) -> vec3f {
    var nearest = 1e30;
    var slot = NO_CELL;
    var behind = 1.0;
    for (var k = 0u; k < neighbours.count; k++) {
        let n = neighbours.clouds[k];
        let s = u32(n.low.w);
        if s == batch.slot {
            continue;
        }
        let span = ray_box_span(n.low.xyz, n.high.xyz, p, -d);
        let enter = max(span.x, 0.0);
        if span.y > enter && enter < nearest {
            nearest = enter;
            slot = s;
            // Where the boxes overlap, only the chord's share behind the point.
            behind = (span.y - enter) / max(span.y - span.x, 1e-6);
        }
    }
    if slot == NO_CELL {
        return vec3f(1.0, 0.0, 0.0);
    }
    let record = light_record(slot);
    let bin = light_bin(d);
    let area = f32(atomicLoad(&cloud_light[record + LIGHT_AREA + bin]));
    var sky_photons = 0.0;
    for (var b = 0u; b < 6u; b++) {
        sky_photons += f32(atomicLoad(&cloud_light[record + LIGHT_COUNT + b]));
    }
    if area <= 0.0 || sky_photons <= 0.0 {
        return vec3f(1.0, 0.0, 0.0);
    }
    let through = f32(atomicLoad(&cloud_light[record + LIGHT_THROUGH + bin])) / area;
    // A bin's exitant power over its solid angle (4π / 6) and the mean outline (its sky
    // photons' mean weight), per sky photon launched: the mean radiance over the outline.
    let count = f32(atomicLoad(&cloud_light[record + LIGHT_COUNT + bin]));
    let flux = bitcast<f32>(atomicLoad(&cloud_light[record + LIGHT_FLUX]));
    let per_power = 6.0 * flux * count / (4.0 * PI * area * sky_photons);
    let sun = f32(atomicLoad(&cloud_light[record + LIGHT_SUN + bin])) * per_power;
    let sky = f32(atomicLoad(&cloud_light[record + LIGHT_SKY + bin])) * per_power;
    return vec3f(pow(saturate(through), behind), sun * behind, sky * behind);
}

// Adds `value` to the record's sum at `index`, in LIGHT_SCALE's fixed point, rounded at random.
fn add_light(index: u32, value: f32, rng: ptr<function, u32>) {
    let scaled = value * LIGHT_SCALE;
    let whole = floor(scaled);
    let rounded = i32(whole) + i32(pcg(rng) < scaled - whole);
    if rounded != 0 {
        atomicAdd(&cloud_light[index], rounded);
    }
}
