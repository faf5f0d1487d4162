// Physical lighting, step 2b (docs/PHYSICAL.md, `physical.multiple = "photons"`): the orders
// of scattering above the first, computed. Photons from the sun and from the sky are traced
// through the extinction grid; each adds its track length, times the power it still carries, to
// the cells of a fluence grid it crosses (a track-length estimator of the fluence φ). The sun's
// photons add only after their first collision (their light before it is the view march's exact
// single scattering); the sky's from the start, so the grid holds the sky's single scattering
// too. Each cell keeps 8 fixed-point sums (atomics): the sun's track length (times the power
// left), the sky's in red, green, blue (times its radiance and 4π), the net flux's luminance
// along x, y, z, and one unused.

@group(1) @binding(0) var density: texture_3d<f32>;
@group(1) @binding(1) var density_sampler: sampler;
@group(1) @binding(2) var<storage, read_write> fluence: array<atomic<i32>>;

// Fixed-point units per unit of the sums.
const FLUENCE_SCALE: f32 = 4096.0;
const LUMINANCE: vec3f = vec3f(0.2126, 0.7152, 0.0722);
const PHOTONS_PER_GROUP: u32 = 64u;
const MAX_COLLISIONS: u32 = 512u;

// A PCG hash step (O'Neill 2014, as in Jarzynski and Olano 2020).
fn pcg(state: ptr<function, u32>) -> f32 {
    *state = *state * 747796405u + 2891336453u;
    var word = ((*state >> ((*state >> 28u) + 4u)) ^ *state) * 277803737u;
    word = (word >> 22u) ^ word;
    return f32(word >> 8u) / 16777216.0;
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

// Adds `value` to sum `k` of `cell`, rounded at random so that small tracks add up unbiased.
fn deposit(cell: u32, k: u32, value: f32, rng: ptr<function, u32>) {
    let scaled = value * FLUENCE_SCALE;
    let whole = floor(scaled);
    let rounded = i32(whole) + i32(pcg(rng) < scaled - whole);
    if rounded != 0 {
        atomicAdd(&fluence[cell * 8u + k], rounded);
    }
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let photon = id.x + id.y * groups.x * PHOTONS_PER_GROUP;
    if photon >= frame.physical_photons.y {
        return;
    }
    var rng = photon * 1664525u + 1013904223u;
    _ = pcg(&rng);
    let from_sun = photon % 2u == 0u;
    let low = frame.volume_min.xyz;
    let high = frame.volume_max.xyz;
    let centre = 0.5 * (low + high);
    let radius = 0.5 * length(high - low);
    var direction = frame.light_direction.xyz;
    // The sky's photons carry its radiance toward where they come from, times 4π (their
    // directions are drawn evenly over the sphere).
    var colour = vec3f(1.0);
    if !from_sun {
        let z = 2.0 * pcg(&rng) - 1.0;
        let a = 2.0 * PI * pcg(&rng);
        let s = sqrt(max(0.0, 1.0 - z * z));
        direction = vec3f(s * cos(a), s * sin(a), z);
        colour = sky_radiance(-direction) * 4.0 * PI;
    }
    // From a point of the disc across the box's bounding sphere, behind it.
    let b = basis(direction);
    let r = sqrt(pcg(&rng)) * radius;
    let angle = 2.0 * PI * pcg(&rng);
    let start = centre - direction * radius * 1.01 + b[0] * (r * cos(angle)) + b[1] * (r * sin(angle));
    let span = ray_box_span(low, high, start, direction);
    if span.y <= max(span.x, 0.0) {
        return;
    }
    let res = f32(frame.physical_photons.z);
    let cells = frame.physical_photons.z;
    let step = 0.5 * (high.x - low.x) / f32(frame.physical_flags.y);
    let albedo = frame.physical_medium.y;
    var at = start + direction * (max(span.x, 0.0) + 1e-4);
    var d = direction;
    var weight = 1.0;
    var survived = 1.0;
    var scattered = false;
    // At most as many collisions as the path-traced references follow (512), which bounds a
    // photon's work where the albedo is 1 and nothing roulettes it.
    for (var bounce = 0u; bounce < MAX_COLLISIONS; bounce++) {
        // A free flight, its track added to the cells it crosses.
        let target_depth = -log(max(1.0 - pcg(&rng), 1e-7));
        var tau = 0.0;
        var t = 0.0;
        var before = sigma_at(at);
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
                let mid = at + d * (t + 0.5 * length);
                let uvw = grid_uvw(mid);
                if all(uvw >= vec3f(0.0)) && all(uvw < vec3f(1.0)) {
                    let c = min(vec3u(uvw * res), vec3u(cells - 1u));
                    let cell = (c.z * cells + c.y) * cells + c.x;
                    let track = weight * length;
                    let flux = d * track * dot(select(colour, frame.physical_sun.rgb, from_sun), LUMINANCE);
                    if from_sun {
                        deposit(cell, 0u, track, &rng);
                    } else {
                        deposit(cell, 1u, track * colour.r, &rng);
                        deposit(cell, 2u, track * colour.g, &rng);
                        deposit(cell, 3u, track * colour.b, &rng);
                    }
                    deposit(cell, 4u, flux.x, &rng);
                    deposit(cell, 5u, flux.y, &rng);
                    deposit(cell, 6u, flux.z, &rng);
                }
            }
            if hit {
                at = at + d * (t + length);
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
            return;
        }
        weight *= albedo;
        scattered = true;
        // Russian roulette on the throughput: a photon goes on while it carries much of its
        // power, as deep in a dense cloud it must.
        let throughput = pow(albedo, f32(bounce + 1u)) * survived;
        if throughput < 0.5 {
            let q = throughput / 0.5;
            if pcg(&rng) > q {
                return;
            }
            weight /= q;
            survived /= q;
        }
        d = scatter(d, &rng);
    }
}
