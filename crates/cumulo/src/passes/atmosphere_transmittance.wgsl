// The transmittance table (atmosphere.rs): per texel a ray (r, mu) to the atmosphere's top,
// its optical depth by the midpoint rule over 80 steps.

@group(0) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(0) @binding(1) var transmittance_out: texture_storage_2d<rgba16float, write>;

const TRANSMITTANCE_STEPS: u32 = 80u;

@compute @workgroup_size(8, 8)
fn build_transmittance(@builtin(global_invocation_id) id: vec3u) {
    if any(vec2f(id.xy) >= TRANSMITTANCE_SIZE) {
        return;
    }
    let uv = (vec2f(id.xy) + 0.5) / TRANSMITTANCE_SIZE;
    let r_mu = air_transmittance_r_mu(uv);
    let r = r_mu.x;
    let mu = r_mu.y;
    let span = air_distance_to_top(r, mu);
    let dt = span / f32(TRANSMITTANCE_STEPS);
    var depth = vec3f(0.0);
    for (var i = 0u; i < TRANSMITTANCE_STEPS; i++) {
        let t = (f32(i) + 0.5) * dt;
        let radius = sqrt(r * r + t * t + 2.0 * r * mu * t);
        depth += air_at(radius - air_planet_radius()).extinction * dt;
    }
    textureStore(transmittance_out, id.xy, vec4f(exp(-depth), 1.0));
}
