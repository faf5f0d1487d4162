// The aerial perspective volume (Hillaire 2020, §5.4): over the view's frustum, 32x32 columns
// of the screen by 32 slices of distance from the eye (slice k ends at CUMULO_AERIAL_DISTANCE_KM
// ((k + 1) / 32)² km: finer near the eye), the light the air between the eye and there
// scatters toward the eye (rgb) and its transmittance (a, the mean of the channels'), through
// each column's centre. After the frame's uniforms (group 0: the view's camera) and the
// scattering (atmosphere_scattering.wgsl); its tables in group 1.

@group(1) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(1) @binding(1) var transmittance_lut: texture_2d<f32>;
@group(1) @binding(2) var atmosphere_sampler: sampler;
@group(1) @binding(3) var multiple_lut: texture_2d<f32>;
@group(1) @binding(5) var multiple_ground_lut: texture_2d<f32>;
@group(1) @binding(6) var aerial_out: texture_storage_3d<rgba16float, write>;

// Sub-steps of the march per slice.
const AERIAL_STEPS: u32 = 2u;

@compute @workgroup_size(8, 8)
fn build_aerial(@builtin(global_invocation_id) id: vec3u) {
    if any(vec2f(id.xy) >= vec2f(CUMULO_AERIAL_SIZE)) {
        return;
    }
    let uv = (vec2f(id.xy) + 0.5) / CUMULO_AERIAL_SIZE;
    let ray = view_ray_ndc(vec2f(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0));
    let direction = ray.direction;
    let sun = atmosphere.sun_direction.xyz;
    let phases = air_phases(direction, sun);
    // The eye on the planet's y axis, the world's up its up (the frame is level over the
    // distances the volume spans).
    let origin = vec3f(0.0, air_planet_radius() + atmosphere.eye.x, 0.0);
    var through = vec3f(1.0);
    var light = vec3f(0.0);
    var t = 0.0;
    for (var k = 0u; k < u32(CUMULO_AERIAL_SIZE); k++) {
        let end = cumulo_aerial_distance(f32(k + 1u) / CUMULO_AERIAL_SIZE);
        let dt = (end - t) / f32(AERIAL_STEPS);
        for (var j = 0u; j < AERIAL_STEPS; j++) {
            let p = origin + direction * (t + (f32(j) + 0.5) * dt);
            // Under the ground, the air is the ground's: nothing more is seen.
            if length(p) >= air_planet_radius() {
                let air = air_point(p, direction, sun, phases);
                let step = exp(-air.extinction * dt);
                light += through * air.source * (1.0 - step) / max(air.extinction, vec3f(1e-9));
                through *= step;
            }
        }
        t = end;
        textureStore(aerial_out, vec3u(id.xy, k), vec4f(light, dot(through, vec3f(1.0 / 3.0))));
    }
}
