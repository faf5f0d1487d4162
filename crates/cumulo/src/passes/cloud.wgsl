// SPEC.md §2-§4: camera-facing billboards, drawn back to front. Each fragment is lit by a
// voxel cone trace toward the sun through the mipmapped volume, and shaped by the
// soft-particle noise fog marched through its sphere; the two combine as rgb = grey * acc,
// alpha = fog alpha.

@group(1) @binding(0) var volume: texture_3d<f32>;
@group(1) @binding(1) var volume_sampler: sampler;
@group(1) @binding(2) var noise: texture_3d<f32>;
@group(1) @binding(3) var noise_sampler: sampler;

struct VertexOutput {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) uv: vec2f,
    @location(2) @interpolate(flat) center: vec3f,
    @location(3) @interpolate(flat) radius: f32,
}

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32, @location(0) sphere: vec4f) -> VertexOutput {
    let corner = quad_corner(vertex_index);
    let world = sphere.xyz
        + sphere.w * (frame.camera_right.xyz * corner.x + frame.camera_up.xyz * corner.y);
    var out: VertexOutput;
    out.clip = frame.camera_clip_from_world * vec4f(world, 1.0);
    out.world = world;
    out.uv = corner * 0.5 + 0.5;
    out.center = sphere.xyz;
    out.radius = sphere.w;
    return out;
}

// SPEC.md §2: step-weighted, mip-blurred count of lit voxels met toward the sun.
fn cone_trace(surface: vec3f) -> f32 {
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    let uvw0 = (surface - frame.volume_min.xyz) / extent;
    // One unit of height is one voxel. At the sun itself (a sun inside the volume), trace
    // along the light's direction.
    let to_sun = frame.sun_position.xyz - surface;
    let toward_sun = select(normalize(to_sun), -frame.light_direction.xyz, dot(to_sun, to_sun) < 1e-8);
    let direction = toward_sun / f32(frame.resolution);
    var height = frame.cone_initial_height;
    var accumulated = 0.0;
    let weight = 1.0 / (f32(frame.cone_steps) * frame.cone_down_scaling);
    for (var i = 1u; i <= frame.cone_steps; i++) {
        let cone_radius = height * frame.cone_tan_half_angle;
        let lod = log2(max(1.0, 2.0 * cone_radius)) + frame.cone_lod_offset;
        let lit = textureSampleLevel(volume, volume_sampler, uvw0 + height * direction, lod).r;
        accumulated += lit * f32(i) * weight;
        height += cone_radius;
    }
    return accumulated;
}

// SPEC.md §3, "Fog": the summed octaves of the noise at a point in noise units.
fn noise_octaves(t: vec3f) -> vec4f {
    var sum = vec4f(0.0);
    var frequency = 1.0;
    var amplitude = 1.0;
    for (var k = 0u; k < frame.noise_octaves; k++) {
        let p = (t + frame.wind_offsets[k].xyz) * frequency;
        sum += amplitude * textureSampleLevel(noise, noise_sampler, p, 0.0);
        frequency *= frame.noise_frequency;
        amplitude *= frame.noise_persistence;
    }
    return sum;
}

// Grey and alpha of the soft-particle fog through the billboard's sphere, or alpha < 0 where
// the view ray misses the sphere.
fn soft_particle_fog(frag_world: vec3f, center: vec3f, radius: f32, uv: vec2f) -> vec2f {
    let eye = frame.camera_position.xyz;
    let ray = normalize(frag_world - eye);
    let oc = eye - center;
    let b = dot(oc, ray);
    let discriminant = b * b - (dot(oc, oc) - radius * radius);
    if discriminant < 0.01 {
        return vec2f(0.0, -1.0);
    }
    let root = sqrt(discriminant);
    let entry = eye + ray * (-b - root);
    let exit = eye + ray * (-b + root);
    var u = (entry - center) / radius;
    let t_entry = entry / frame.noise_scale;
    let t_exit = exit / frame.noise_scale;
    let span = f32(frame.noise_max_steps - frame.noise_min_steps);
    let n = u32(min(length(t_exit - t_entry) / frame.noise_step_size, span)) + frame.noise_min_steps;
    let dt = (t_exit - t_entry) / f32(n - 1u);
    var t = t_entry;
    var opacity = 0.0;
    var light = 0.0;
    for (var i = 0u; i < n; i++) {
        var c = noise_octaves(t);
        c.a = abs(c.a);
        let shaded = c.xyz + u;
        opacity += c.a * (1.0 - dot(u, u));
        light += saturate(dot(shaded, vec3f(0.0, 1.0, 0.0)) * 0.5 + 0.5);
        t += dt;
        // The reference advances u in noise units; noise_opacity is tuned to that.
        u += dt;
    }
    let samples = f32(n - 1u);
    let grey = frame.noise_min_color + frame.noise_color_scale * light / samples;
    let edge = max(0.0, 1.0 - 2.0 * length(uv - 0.5));
    let alpha = saturate(opacity * frame.noise_opacity / samples) * edge;
    return vec2f(grey, alpha);
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4f {
    let s = spherical_profile(in.center, in.radius, in.world);
    if s < 0.01 {
        discard;
    }
    let toward_camera = -frame.camera_forward.xyz;
    let surface = in.world + toward_camera * in.radius * s;
    let cone_on = frame.cone_enabled != 0u;
    var acc = 1.0;
    if cone_on {
        acc = cone_trace(surface);
    }
    var color: vec4f;
    if frame.noise_enabled != 0u {
        let fog = soft_particle_fog(in.world, in.center, in.radius, in.uv);
        if fog.y < 0.0 {
            discard;
        }
        color = vec4f(vec3f(fog.x * acc), fog.y);
    } else if cone_on {
        color = vec4f(acc);
    } else {
        color = vec4f(1.0, 1.0, 1.0, s);
    }
    return to_target(saturate(color));
}
