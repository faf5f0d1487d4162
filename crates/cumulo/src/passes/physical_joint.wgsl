// Physical lighting's view march through up to four clouds whose boxes meet (physical.wgsl,
// march_order.rs): one march over the union of the ray's spans through their boxes, sampling
// every member's grids at each step. Where media overlap, their extinctions add and the light
// they scatter is their mean weighted by each one's σt. The frame's uniforms are the first
// member's; the members differ only in box, grids and step.

struct Member {
    // The box's low corner; w: its grids' resolution.
    box_min: vec4f,
    // The box's high corner; w: the length of a step through it (its diagonal over its
    // steps per diagonal).
    box_max: vec4f,
}

struct Members {
    // x: how many members (1 to 4).
    count: vec4u,
    member: array<Member, 4>,
}

@group(1) @binding(0) var<uniform> members: Members;
@group(1) @binding(1) var grid_sampler: sampler;
@group(1) @binding(2) var density_0: texture_3d<f32>;
@group(1) @binding(3) var density_1: texture_3d<f32>;
@group(1) @binding(4) var density_2: texture_3d<f32>;
@group(1) @binding(5) var density_3: texture_3d<f32>;
@group(1) @binding(6) var lighting_0: texture_3d<f32>;
@group(1) @binding(7) var lighting_1: texture_3d<f32>;
@group(1) @binding(8) var lighting_2: texture_3d<f32>;
@group(1) @binding(9) var lighting_3: texture_3d<f32>;

fn member_span(m: Member, eye: vec3f, direction: vec3f) -> vec2f {
    let inverse = 1.0 / direction;
    let a = (m.box_min.xyz - eye) * inverse;
    let b = (m.box_max.xyz - eye) * inverse;
    let near = min(a, b);
    let far = max(a, b);
    return vec2f(max(max(near.x, near.y), near.z), min(min(far.x, far.y), far.z));
}

fn member_hit(span: vec2f) -> bool {
    return span.y > max(span.x, 0.0);
}

// From the first box the ray enters to the last it leaves (empty where it meets none).
fn ray_span(eye: vec3f, direction: vec3f) -> vec2f {
    var spans = vec2f(NO_SCENE, -NO_SCENE);
    for (var k = 0u; k < members.count.x; k++) {
        let span = member_span(members.member[k], eye, direction);
        if member_hit(span) {
            spans = vec2f(min(spans.x, span.x), max(spans.y, span.y));
        }
    }
    return spans;
}

// Steps as fine as the finest member the ray meets, at most four members' worth of steps.
fn march_steps(eye: vec3f, direction: vec3f, start: f32, span_end: f32) -> u32 {
    var step = NO_SCENE;
    for (var k = 0u; k < members.count.x; k++) {
        let m = members.member[k];
        if member_hit(member_span(m, eye, direction)) {
            step = min(step, m.box_max.w);
        }
    }
    return clamp(u32(ceil((span_end - start) / step)), 1u, 4096u);
}

// Adds member `m`'s σt and σt J at `p` into `total`, where `p` is inside its box.
fn add_member(
    density: texture_3d<f32>,
    lighting: texture_3d<f32>,
    m: Member,
    p: vec3f,
    direction: vec3f,
    cos_theta: f32,
    total: ptr<function, Medium>,
) {
    let uvw = (p - m.box_min.xyz) / (m.box_max.xyz - m.box_min.xyz);
    if any(uvw < vec3f(0.0)) || any(uvw > vec3f(1.0)) {
        return;
    }
    let sigma_t = textureSampleLevel(density, grid_sampler, uvw, 0.0).r;
    if sigma_t <= 1e-6 {
        return;
    }
    let res = m.box_min.w;
    let light = textureSampleLevel(lighting, grid_sampler, lighting_uvw(uvw, 0.0, res), 0.0);
    let sky_xy = textureSampleLevel(lighting, grid_sampler, lighting_uvw(uvw, 1.0, res), 0.0);
    (*total).sigma_t += sigma_t;
    (*total).scattered += sigma_t * scattering(light, sky_xy, direction, cos_theta);
}

fn medium_at(p: vec3f, direction: vec3f, cos_theta: f32) -> Medium {
    var total = Medium(0.0, vec3f(0.0));
    let count = members.count.x;
    add_member(density_0, lighting_0, members.member[0], p, direction, cos_theta, &total);
    if count > 1u {
        add_member(density_1, lighting_1, members.member[1], p, direction, cos_theta, &total);
    }
    if count > 2u {
        add_member(density_2, lighting_2, members.member[2], p, direction, cos_theta, &total);
    }
    if count > 3u {
        add_member(density_3, lighting_3, members.member[3], p, direction, cos_theta, &total);
    }
    if total.sigma_t > 0.0 {
        total.scattered /= total.sigma_t;
    }
    return total;
}
