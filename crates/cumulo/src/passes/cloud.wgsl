// SPEC.md §2-§4: camera-facing billboards, drawn back to front. Each fragment is lit by a
// voxel cone trace toward the sun through the mipmapped volume, and shaped by the
// soft-particle noise fog marched through its sphere; the two combine as rgb = grey * acc,
// alpha = fog alpha.

@group(1) @binding(2) var noise: texture_3d<f32>;
@group(1) @binding(3) var noise_sampler: sampler;
// The cone trace of every voxel, where `performance.light_volume` is on (light_volume.wgsl).
@group(1) @binding(4) var light_volume: texture_3d<f32>;
// The noise octaves' sums over the volume (`performance.fog_volume`, fog_volume.wgsl).
@group(1) @binding(5) var fog_volume: texture_3d<f32>;
// The other clouds' optical depth toward the sun over the light square (sky_shadow.rs).
@group(1) @binding(6) var entry_light: texture_2d<f32>;

struct VertexOutput {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) uv: vec2f,
    @location(2) @interpolate(flat) center: vec3f,
    @location(3) @interpolate(flat) radius: f32,
    // Fades the billboard out as the near plane comes within a radius of its center, so that
    // a camera flying through the cloud sees no billboard pop when the near plane cuts it.
    @location(4) @interpolate(flat) near_fade: f32,
    // The sphere's share of the cloud's density (`Billboard::density`): its opacity's share.
    @location(5) @interpolate(flat) density: f32,
}

@vertex
fn vs_main(
    @builtin(vertex_index) vertex_index: u32,
    @location(0) sphere: vec4f,
    @location(1) density: f32,
) -> VertexOutput {
    let corner = quad_corner(vertex_index);
    let world = sphere.xyz
        + sphere.w * (frame.camera_right.xyz * corner.x + frame.camera_up.xyz * corner.y);
    var out: VertexOutput;
    out.clip = frame.camera_clip_from_world * vec4f(world, 1.0);
    out.world = world;
    out.uv = corner * 0.5 + 0.5;
    out.center = sphere.xyz;
    out.radius = sphere.w;
    out.near_fade = near_fade(sphere.xyz, sphere.w);
    out.density = density;
    return out;
}

// 1 for a billboard whose center lies at least a radius beyond the near plane, falling to 0
// as the near plane reaches the center (where the billboard would be clipped).
fn near_fade(center: vec3f, radius: f32) -> f32 {
    let depth = dot(center - frame.camera_position.xyz, frame.camera_forward.xyz);
    return saturate((depth - frame.camera_near.x) / radius);
}

// The summed octaves (gradient xyz, density) at `t` in noise units: read from the fog volume
// where it covers `t` (`performance.fog_volume`), else summed from the noise texture.
fn fog_octaves(t: vec3f) -> vec4f {
    let res = f32(frame.fog_volume_resolution);
    if res > 0.0 {
        let world = t * frame.noise_scale;
        let uvw = (world - frame.volume_min.xyz) / (frame.volume_max.xyz - frame.volume_min.xyz);
        let margin = 0.5 / res;
        if all(uvw >= vec3f(margin)) && all(uvw <= vec3f(1.0 - margin)) {
            return textureSampleLevel(fog_volume, volume_sampler, uvw, 0.0);
        }
    }
    return noise_octaves(noise, noise_sampler, t);
}

// Grey and alpha of the soft-particle fog through the billboard's sphere, or alpha < 0 where
// the view ray misses the sphere. As in the reference, the sample count is fractional: the
// march takes ceil(n) samples spaced by the chord over n - 1, and both sums are divided by
// n - 1; and the light term is the up component of the normalized sum of the noise gradient
// and the sphere's normal. A host scene at distance `limit` along the ray ends the march: the
// samples beyond it add no opacity (the alpha fades as the scene enters the sphere) and the
// grey is the mean of the samples before it.
fn soft_particle_fog(frag_world: vec3f, center: vec3f, radius: f32, uv: vec2f, limit: f32) -> vec2f {
    let view_ray = view_ray_through(frag_world);
    let eye = view_ray.origin;
    let ray = view_ray.direction;
    let oc = eye - center;
    let b = dot(oc, ray);
    let discriminant = b * b - (dot(oc, oc) - radius * radius);
    if discriminant < 0.01 {
        return vec2f(0.0, -1.0);
    }
    let root = sqrt(discriminant);
    if limit <= -b - root {
        return vec2f(0.0, -1.0);
    }
    let entry = eye + ray * (-b - root);
    let exit = eye + ray * (-b + root);
    var u = (entry - center) / radius;
    let t_entry = entry / frame.noise_scale;
    let t_exit = exit / frame.noise_scale;
    let span = f32(frame.noise_max_steps - frame.noise_min_steps);
    let n = min(length(t_exit - t_entry) / frame.noise_step_size, span)
        + f32(frame.noise_min_steps);
    let dt = (t_exit - t_entry) / (n - 1.0);
    // Samples at or beyond this many steps from the entry lie behind the scene.
    let visible_steps = (limit - (-b - root)) / (2.0 * root) * (n - 1.0);
    var t = t_entry;
    var opacity = 0.0;
    var light = 0.0;
    var taken = 0.0;
    var visible = 0.0;
    for (var i = 0u; f32(i) < n; i++) {
        // Samples below the cloud's flat base (`[shape]`) add nothing: the sphere is cut there.
        if f32(i) < visible_steps && t.y * frame.noise_scale >= frame.shape.x {
            let c = fog_octaves(t);
            opacity += abs(c.a) * (1.0 - dot(u, u));
            light += saturate(fog_normal_up(c.xyz, u) * 0.5 + 0.5);
            visible += 1.0;
        }
        taken += 1.0;
        t += dt;
        // The reference advances u in noise units; noise_opacity is tuned to that.
        u += dt;
    }
    if visible < 1.0 {
        return vec2f(0.0, -1.0);
    }
    let samples = n - 1.0;
    var mean_light = light / samples;
    if visible < taken {
        mean_light *= taken / visible;
    }
    let grey = frame.noise_min_color + frame.noise_color_scale * mean_light;
    let edge = max(0.0, 1.0 - 2.0 * length(uv - 0.5));
    let alpha = saturate(opacity * frame.noise_opacity / samples) * edge;
    return vec2f(grey, alpha);
}

// The share of the sphere's chord along the view ray through `frag_world` that lies before
// the scene at distance `limit` (1 without a scene, or where the ray misses the sphere).
fn chord_before(frag_world: vec3f, center: vec3f, radius: f32, limit: f32) -> f32 {
    if limit >= NO_SCENE {
        return 1.0;
    }
    let view_ray = view_ray_through(frag_world);
    let oc = view_ray.origin - center;
    let b = dot(oc, view_ray.direction);
    let discriminant = b * b - (dot(oc, oc) - radius * radius);
    if discriminant <= 0.0 {
        return saturate(sign(limit - dot(center - view_ray.origin, view_ray.direction)));
    }
    let root = sqrt(discriminant);
    return saturate((limit - (-b - root)) / (2.0 * root));
}

// The up component of normalize(gradient + normalize(u)), 0 where that sum vanishes.
fn fog_normal_up(gradient: vec3f, u: vec3f) -> f32 {
    let normal = gradient + u * inverseSqrt(max(dot(u, u), 1e-12));
    let length_squared = dot(normal, normal);
    if length_squared < 1e-12 {
        return 0.0;
    }
    return normal.y * inverseSqrt(length_squared);
}

// The fragment's color before blending (straight alpha), or alpha < 0 where it is discarded.
fn shade(in: VertexOutput) -> vec4f {
    let s = spherical_profile(in.center, in.radius, in.world);
    if s < 0.01 {
        return vec4f(-1.0);
    }
    let limit = scene_distance_at(in.clip.xy);
    var fog = vec2f(1.0, s);
    var visible = 1.0;
    if frame.noise_enabled != 0u {
        fog = soft_particle_fog(in.world, in.center, in.radius, in.uv, limit);
        if fog.y < 0.0 {
            return vec4f(-1.0);
        }
    } else {
        visible = chord_before(in.world, in.center, in.radius, limit);
        if visible <= 0.0 {
            return vec4f(-1.0);
        }
    }
    let cone_on = frame.cone_enabled != 0u;
    var acc = 1.0;
    if cone_on {
        let toward_camera = -frame.camera_forward.xyz;
        let surface = in.world + toward_camera * in.radius * s;
        // The sunlight the clouds between this one and the sun let through. Paper lighting
        // scatters once, so it takes their diffuse transmittance, direct and scattered light
        // together, of a layer of optical depth τ (two-stream, asymmetry g = 0.85 of cloud
        // droplets): 1 / (1 + 3/4 (1 - g) τ), not the direct light alone, exp(-τ). It has no
        // sky light either: `noise.min_color` of the light (the floor of its noise shading)
        // stands for it, and no cloud takes it away.
        let tau = between_clouds_depth(entry_light, volume_sampler, surface);
        let between = mix(frame.noise_min_color, 1.0, 1.0 / (1.0 + 0.1125 * tau));
        if frame.light_volume_enabled != 0u {
            let extent = frame.volume_max.xyz - frame.volume_min.xyz;
            let uvw = (surface - frame.volume_min.xyz) / extent;
            acc = textureSampleLevel(light_volume, volume_sampler, uvw, 0.0).r;
        } else {
            acc = cone_trace(surface);
        }
        acc *= between;
    }
    var color: vec4f;
    if frame.noise_enabled != 0u {
        color = vec4f(vec3f(fog.x * acc), fog.y);
    } else if cone_on {
        color = vec4f(acc, acc, acc, acc * visible);
    } else {
        color = vec4f(1.0, 1.0, 1.0, s * visible);
    }
    color.a *= in.near_fade * in.density;
    color = vec4f(color.rgb * frame.paper_tint.rgb, color.a);
    return to_target(vec4f(through_air_paper(in, saturate(color.rgb)), saturate(color.a)));
}

// The billboard's display colour `color` (sRGB-encoded, as paper lighting's are) seen through
// the air between the eye and the fragment (the atmosphere's aerial perspective): paper
// lighting is display-referred, so its colour is faded, in display-linear light, toward the
// haze's own display colour (the air's light over its opacity, exposed and tone-mapped as the
// sky behind is) by the air's opacity. Unchanged where the atmosphere or its aerial perspective
// is off.
fn through_air_paper(in: VertexOutput, color: vec3f) -> vec3f {
    let air = atmosphere_aerial(pixel_ndc(in.clip.xy), distance(in.world, frame.camera_position.xyz));
    let opacity = 1.0 - air.a;
    if opacity <= 1e-4 {
        return color;
    }
    let haze = exposed(air.rgb / opacity);
    return linear_to_srgb(saturate(srgb_to_linear(color) * air.a + opacity * haze));
}

// The first implementation: blended back to front into the target.
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4f {
    let color = shade(in);
    if color.a < 0.0 {
        discard;
    }
    return color;
}

// `performance.early_termination`: blended front to back (premultiplied, "under") into the
// accumulation image. A pixel that the batches before this one made opaque is skipped before
// any shading. The skip is a branch around the shading, not a `discard`: a discarded
// invocation may still run to the end with its lane masked (llvmpipe does), a branch that no
// lane takes is jumped over. A fragment that adds nothing returns zero, which the blend
// leaves without effect.
@group(3) @binding(0) var opacity_snapshot: texture_2d<f32>;

fn front_to_back(in: VertexOutput) -> vec4f {
    let covered = textureLoad(opacity_snapshot, vec2i(in.clip.xy), 0).a;
    var color = vec4f(0.0);
    if covered < frame.opaque_alpha {
        color = shade(in);
    }
    let alpha = max(color.a, 0.0);
    return vec4f(color.rgb * alpha, alpha);
}

@fragment
fn fs_front_to_back(in: VertexOutput) -> @location(0) vec4f {
    return front_to_back(in);
}

// Temporal reuse's layer: the accumulation, and in a second image blended the same way the
// distance along the view ray to the billboard's sphere centre times the fragment's alpha
// (red) and its alpha: red / alpha is the cloud's transmittance-weighted depth.
struct LayerOutput {
    @location(0) color: vec4f,
    @location(1) depth: vec4f,
}

@fragment
fn fs_front_to_back_depth(in: VertexOutput) -> LayerOutput {
    let color = front_to_back(in);
    let ray = view_ray_through(in.world);
    let distance = dot(in.center - ray.origin, ray.direction);
    return LayerOutput(color, vec4f(distance * color.a, 0.0, 0.0, color.a));
}
