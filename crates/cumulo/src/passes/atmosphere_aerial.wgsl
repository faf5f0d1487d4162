// The aerial perspective volume (Hillaire 2020, §5.4) and the light shafts: over the view's
// frustum, columns of the screen (32x32, or one per `shaft_pixels` of the target with the
// shafts) by 32 slices of distance from the eye (slice k ends at CUMULO_AERIAL_DISTANCE_KM
// ((k + 1) / 32)² km: finer near the eye), the light the air between the eye and there
// scatters toward the eye (rgb) and its transmittance (a, the mean of the channels'), through
// each column's centre. With the shafts, the light scattered once from the sun reaches each
// point through the clouds' shadow map (shadow.wgsl's lookup), and what the shadows take from a
// whole column goes to the shafts' image, which the sky behind the clouds loses. After the
// frame's uniforms (group 0: the view's camera), the scattering (atmosphere_scattering.wgsl)
// and the shadow lookup (shadow.wgsl); its tables in group 1, the shadow map in group 2.

@group(1) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(1) @binding(1) var transmittance_lut: texture_2d<f32>;
@group(1) @binding(2) var atmosphere_sampler: sampler;
@group(1) @binding(3) var multiple_lut: texture_2d<f32>;
@group(1) @binding(5) var multiple_ground_lut: texture_2d<f32>;
// The volume's texels as half floats (rg, then ba), row after row, each row
// `aerial_row_texels` long, slice after slice: copied into the 3D texture after the pass (a
// buffer, because wgpu's GL backend writes only the first slice of a 3D storage texture).
@group(1) @binding(6) var<storage, read_write> aerial_out: array<vec2u>;
@group(1) @binding(7) var shafts_out: texture_storage_2d<rgba16float, write>;

// Texels a row of the volume's buffer holds: the columns, rounded up to 32 (256 bytes, the
// copy's row alignment).
fn aerial_row_texels(columns: u32) -> u32 {
    return (columns + 31u) / 32u * 32u;
}

struct Shafts {
    // World to the shadow map's space (shadow.wgsl).
    map_from_world: mat4x4f,
    // 1 where the shadow map is read (x); the share of the map's width over which its edge
    // fades to no shadow (y).
    flags: vec4f,
}

@group(2) @binding(0) var shaft_map: texture_2d<f32>;
@group(2) @binding(1) var<uniform> shafts: Shafts;

// Sub-steps of the march per slice, without and with the shafts.
const AERIAL_STEPS: u32 = 2u;
const SHAFT_STEPS: u32 = 4u;

// The share of the sunlight that reaches world point `world` past the clouds: the shadow map's
// (1 off it), faded to 1 toward the map's edge so that the shafts do not end on a line.
fn shaft_sunlit(world: vec3f) -> f32 {
    if shafts.flags.x < 0.5 {
        return 1.0;
    }
    let p = shafts.map_from_world * vec4f(world, 1.0);
    let edge = min(min(p.x, 1.0 - p.x), min(p.y, 1.0 - p.y));
    if edge <= 0.0 {
        return 1.0;
    }
    let through = cumulo_cloud_transmittance(shaft_map, shafts.map_from_world, world);
    return mix(1.0, through, saturate(edge / max(shafts.flags.y, 1e-6)));
}

@compute @workgroup_size(8, 8)
fn build_aerial(@builtin(global_invocation_id) id: vec3u) {
    // The volume's columns are the shafts' image's.
    let columns = textureDimensions(shafts_out);
    let row = aerial_row_texels(columns.x);
    if any(id.xy >= columns) {
        return;
    }
    let uv = (vec2f(id.xy) + 0.5) / vec2f(columns);
    let ray = view_ray_ndc(vec2f(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0));
    let direction = ray.direction;
    let sun = atmosphere.sun_direction.xyz;
    let phases = air_phases(direction, sun);
    let units_per_km = 1.0 / atmosphere.radii.z;
    let steps = select(AERIAL_STEPS, SHAFT_STEPS, shafts.flags.x > 0.5);
    // The eye on the planet's y axis, the world's up its up (the frame is level over the
    // distances the volume spans).
    let origin = vec3f(0.0, air_planet_radius() + atmosphere.eye.x, 0.0);
    var through = vec3f(1.0);
    var light = vec3f(0.0);
    var shadowed = vec3f(0.0);
    var t = 0.0;
    for (var k = 0u; k < u32(CUMULO_AERIAL_SIZE); k++) {
        let end = cumulo_aerial_distance(f32(k + 1u) / CUMULO_AERIAL_SIZE);
        let dt = (end - t) / f32(steps);
        for (var j = 0u; j < steps; j++) {
            let s = t + (f32(j) + 0.5) * dt;
            let p = origin + direction * s;
            // Under the ground, the air is the ground's: nothing more is seen.
            if length(p) >= air_planet_radius() {
                let sunlit = shaft_sunlit(ray.origin + direction * (s * units_per_km));
                let air = air_point_lit(p, direction, sun, phases, sunlit);
                let step = exp(-air.extinction * dt);
                let share = through * (1.0 - step) / max(air.extinction, vec3f(1e-9));
                light += share * air.source;
                shadowed += share * air.shadowed;
                through *= step;
            }
        }
        t = end;
        let texel = vec4f(light, dot(through, vec3f(1.0 / 3.0)));
        let index = (k * columns.y + id.y) * row + id.x;
        aerial_out[index] = vec2u(pack2x16float(texel.rg), pack2x16float(texel.ba));
    }
    textureStore(shafts_out, id.xy, vec4f(shadowed, 0.0));
}
