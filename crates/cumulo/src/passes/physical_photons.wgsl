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

const LUMINANCE: vec3f = vec3f(0.2126, 0.7152, 0.0722);
const PHOTONS_PER_GROUP: u32 = 64u;
const MAX_COLLISIONS: u32 = 512u;
const NO_CELL: u32 = 0xffffffffu;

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

// Adds a cell's gathered track to its sums: the sun's, or the sky's split by `up` (the share
// of the sky's colour straight up in the photon's), and the moments times `luminance`.
fn flush(g: Gathered, from_sun: bool, up: f32, luminance: f32, rng: ptr<function, u32>) {
    if g.cell == NO_CELL {
        return;
    }
    if from_sun {
        deposit(g.cell, 0u, g.track, rng);
    } else {
        deposit(g.cell, 1u, g.track * (1.0 - up), rng);
        deposit(g.cell, 2u, g.track * up, rng);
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

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let photon = id.x + id.y * groups.x * PHOTONS_PER_GROUP;
    if photon >= batch.photons {
        return;
    }
    // Each photon's stream starts at a hash of its number and the batch's seed: streams from
    // consecutive numbers through the same affine step would be affine images of each other.
    var rng = hash_u32(hash_u32(photon) ^ (batch.seed * 2654435761u));
    let from_sun = photon % 2u == 0u;
    let units = photon_units();
    var direction = frame.light_direction.xyz;
    // The sky's photons carry its radiance toward where they come from, times 4π (their
    // directions are drawn evenly over the sphere): `up` of its colour straight up, the rest
    // of its colour toward the horizon.
    var up = 0.0;
    var luminance = dot(frame.physical_sun.rgb, LUMINANCE) / units.flux;
    if !from_sun {
        let z = 2.0 * pcg(&rng) - 1.0;
        let a = 2.0 * PI * pcg(&rng);
        let s = sqrt(max(0.0, 1.0 - z * z));
        direction = vec3f(s * cos(a), s * sin(a), z);
        up = saturate(-direction.y);
        luminance = dot(sky_radiance(-direction), LUMINANCE) * 4.0 * PI / units.flux;
    }
    let entry = entry_point(direction, &rng);
    // Each photon stands for its share of the light through the outline, in the area's unit;
    // the sun's dimmed by the clouds between.
    var weight = entry.w / units.area;
    if from_sun {
        weight *= exp(-between_clouds_depth(entry_light, density_sampler, entry.xyz));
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
            if scattered || !from_sun {
                let uvw = grid_uvw(at + d * (t + 0.5 * length));
                if all(uvw >= vec3f(0.0)) && all(uvw < vec3f(1.0)) {
                    let c = min(vec3u(uvw * res), vec3u(cells - 1u));
                    let cell = (c.z * cells + c.y) * cells + c.x;
                    if cell != gathered.cell {
                        flush(gathered, from_sun, up, luminance, &rng);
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
    flush(gathered, from_sun, up, luminance, &rng);
}
