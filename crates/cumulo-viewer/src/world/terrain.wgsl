// The demo world's terrain (world/terrain.rs): a height-field mesh lit by cumulo's sun, with
// the clouds' shadow read through cumulo's shipped `cumulo_cloud_transmittance` (shadow.wgsl,
// included before this file). Paper lighting: display colors, as the paper's clouds; physical
// lighting: radiance in the clouds' units, exposed and tone-mapped as they are.

struct Terrain {
    clip_from_world: mat4x4f,
    map_from_world: mat4x4f,
    // Unit vector toward the sun; w = 1 where the shadow map is read.
    to_sun: vec4f,
    // Sun color (paper) or irradiance (physical); w = exposure (paper: of the haze).
    sun: vec4f,
    // Ambient light: sky radiance (physical) or share (paper); w = 0 paper, 1 physical
    // tone-mapped, 2 physical linear.
    ambient: vec4f,
    // Reflectance on the valley floor; w = the floor's height.
    low: vec4f,
    // Reflectance on the hilltops; w = the hills' height.
    high: vec4f,
    // The eye (xyz) and the atmosphere's km per world unit (w; 0: no aerial perspective).
    aerial: vec4f,
    // x = 1 where the target needs the sRGB encoding written by the shader.
    flags: vec4u,
}

@group(0) @binding(0) var<uniform> terrain: Terrain;
@group(0) @binding(1) var cloud_shadow_map: texture_2d<f32>;
@group(0) @binding(2) var aerial_volume: texture_3d<f32>;
@group(0) @binding(3) var aerial_sampler: sampler;

struct VertexOutput {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
}

@vertex
fn vs_main(@location(0) position: vec3f, @location(1) normal: vec3f) -> VertexOutput {
    var out: VertexOutput;
    out.clip = terrain.clip_from_world * vec4f(position, 1.0);
    out.world = position;
    out.normal = normal;
    return out;
}

fn aces(x: vec3f) -> vec3f {
    return saturate((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14));
}

fn encode_srgb(c: vec3f) -> vec3f {
    return select(1.055 * pow(c, vec3f(1.0 / 2.4)) - 0.055, c * 12.92, c <= vec3f(0.0031308));
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4f {
    let n = normalize(in.normal);
    let rise = saturate((in.world.y - terrain.low.w) / max(terrain.high.w, 1e-3));
    // Steep slopes show rock, flat ground the floor's color.
    let steep = 1.0 - smoothstep(0.6, 0.9, n.y);
    let albedo = mix(terrain.low.rgb, terrain.high.rgb, saturate(rise * 1.4 + steep * 0.6));
    var sunlight = 1.0;
    if terrain.to_sun.w > 0.0 {
        sunlight = cumulo_cloud_transmittance(cloud_shadow_map, terrain.map_from_world, in.world);
    }
    let direct = max(dot(n, terrain.to_sun.xyz), 0.0) * sunlight;
    let mode = terrain.ambient.w;
    // The air between the eye and the point (cumulo's aerial perspective, aerial.wgsl): its
    // light (rgb) and transmittance (a); none without it.
    var air = vec4f(0.0, 0.0, 0.0, 1.0);
    if terrain.aerial.w > 0.0 {
        air = cumulo_aerial_perspective(aerial_volume, aerial_sampler, terrain.clip_from_world,
            terrain.aerial.xyz, terrain.aerial.w, in.world);
    }
    var color: vec3f;
    if mode < 0.5 {
        // Paper lighting: a share of ambient light plus the sun's color, display-referred: faded
        // toward the haze's own display colour (the air's light over its opacity, exposed and
        // tone-mapped as the sky is) by the air's opacity, as paper lighting's clouds are.
        color = saturate(albedo * (terrain.ambient.rgb + terrain.sun.rgb * direct));
        let opacity = 1.0 - air.a;
        if opacity > 1e-4 {
            color = color * air.a + opacity * aces(air.rgb / opacity * terrain.sun.w);
        }
    } else {
        // Lambertian radiance: albedo / π (E_sun cos θ T) + albedo × the sky's mean radiance;
        // seen through the same air as the clouds (cumulo's aerial perspective, aerial.wgsl).
        var radiance = albedo * (terrain.sun.rgb * direct / 3.14159265 + terrain.ambient.rgb);
        radiance = radiance * air.a + air.rgb;
        if mode > 1.5 {
            return vec4f(radiance, 1.0);
        }
        color = aces(radiance * terrain.sun.w);
    }
    color = saturate(color);
    if terrain.flags.x != 0u {
        color = encode_srgb(color);
    }
    return vec4f(color, 1.0);
}
