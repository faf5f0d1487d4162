// Physical lighting's view march through up to MAX_JOINT clouds whose boxes meet (physical.wgsl,
// march_order.rs). Each member is stepped along the ray exactly as its own march would step it
// (physical_one.wgsl), and the members' steps are taken in the order of their distance along
// the ray, whichever member each belongs to: where the boxes overlap the members' thin slabs
// interleave, so the ray itself orders the clouds, at the cost of the clouds' own steps. The
// frame's uniforms are the first member's; the members differ only in box, grids and step.

struct Member {
    // The box's low corner; w: its grids' resolution.
    box_min: vec4f,
    // The box's high corner; w: the length of a step through it (its diagonal over its
    // steps per diagonal).
    box_max: vec4f,
}

struct Members {
    // x: how many members (1 to MAX_JOINT); y: the atlas's slot resolution.
    count: vec4u,
    member: array<Member, MAX_JOINT>,
}

// The members' grids copied into two atlases, member k's extinction grid at z = k R of the
// first (R x R x MAX_JOINT R), its two lighting grids at z = 2k R of the second
// (R x R x 2 MAX_JOINT R), each from its slot's corner.
@group(1) @binding(0) var<uniform> members: Members;
@group(1) @binding(1) var grid_sampler: sampler;
@group(1) @binding(2) var density_atlas: texture_3d<f32>;
@group(1) @binding(3) var lighting_atlas: texture_3d<f32>;

// One member's steps along the ray: from `start`, `steps` of `whole` (the last may be cut at
// `end`), `next` the next to take.
struct Track {
    start: f32,
    whole: f32,
    end: f32,
    steps: u32,
    next: u32,
}

fn gather_ray(g: ptr<function, Gathered>, eye: vec3f, direction: vec3f, scene: f32, within: f32) {
    var tracks: array<Track, MAX_JOINT>;
    var left = 0u;
    for (var k = 0u; k < MAX_JOINT; k++) {
        tracks[k] = Track(0.0, 0.0, 0.0, 0u, 0u);
        if k >= members.count.x {
            continue;
        }
        let m = members.member[k];
        let span = ray_box_span(m.box_min.xyz, m.box_max.xyz, eye, direction);
        let start = max(span.x, 0.0);
        let end = min(span.y, scene);
        if end <= start {
            continue;
        }
        let steps = max(1u, u32(ceil((span.y - start) / m.box_max.w)));
        tracks[k] = Track(start, (span.y - start) / f32(steps), end, steps, 0u);
        left += steps;
    }
    let cos_theta = dot(frame.light_direction.xyz, -direction);
    for (var n = 0u; n < left; n++) {
        // The member whose next step starts nearest.
        var best = MAX_JOINT;
        var best_start = NO_SCENE;
        for (var k = 0u; k < members.count.x; k++) {
            let t = tracks[k];
            let step_start = t.start + f32(t.next) * t.whole;
            if t.next < t.steps && step_start < t.end && step_start < best_start {
                best = k;
                best_start = step_start;
            }
        }
        if best == MAX_JOINT {
            break;
        }
        tracks[best].next += 1u;
        let ds = min(tracks[best].whole, tracks[best].end - best_start);
        let distance = best_start + within * ds;
        let medium = member_medium(best, eye + direction * distance, direction, cos_theta);
        if medium.sigma_t <= 1e-6 {
            continue;
        }
        if gather(g, medium, ds, distance) {
            break;
        }
    }
}

// Member `k`'s medium at `p` inside its box, from its slots of the atlases: its grids' texel
// coordinates clamped half a texel inside, as the sampler's edge clamp is for one cloud.
fn member_medium(k: u32, p: vec3f, direction: vec3f, cos_theta: f32) -> Medium {
    let m = members.member[k];
    let res = m.box_min.w;
    let atlas = f32(members.count.y);
    let uvw = (p - m.box_min.xyz) / (m.box_max.xyz - m.box_min.xyz);
    let texel = clamp(uvw * res, vec3f(0.5), vec3f(res - 0.5));
    let xy = texel.xy / atlas;
    let slot = f32(k) * atlas;
    let density_uvw = vec3f(xy, (slot + texel.z) / (f32(MAX_JOINT) * atlas));
    let sigma_t = textureSampleLevel(density_atlas, grid_sampler, density_uvw, 0.0).r;
    if sigma_t <= 1e-6 {
        return Medium(0.0, vec3f(0.0));
    }
    let sun_z = (2.0 * slot + texel.z) / (2.0 * f32(MAX_JOINT) * atlas);
    let sky_z = (2.0 * slot + res + texel.z) / (2.0 * f32(MAX_JOINT) * atlas);
    let light = textureSampleLevel(lighting_atlas, grid_sampler, vec3f(xy, sun_z), 0.0);
    let sky_xy = textureSampleLevel(lighting_atlas, grid_sampler, vec3f(xy, sky_z), 0.0);
    return Medium(sigma_t, scattering(light, sky_xy, direction, cos_theta));
}
