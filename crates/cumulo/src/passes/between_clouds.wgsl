// The optical depth of the other clouds between world point `p` and the sun: their shadow
// columns laid over this cloud's light square (`entry`, a sum of shadow_sum.wgsl), counted
// down to `p`'s light depth as shadow.wgsl counts a column, growing linearly from where the
// columns start to where they end; 0 for a cloud alone. Comes after common.wgsl, shadow.wgsl
// and shadow_sum.wgsl.
fn between_clouds_depth(entry: texture_2d<f32>, entry_sampler: sampler, p: vec3f) -> f32 {
    let d = p - frame.light_eye.xyz;
    let uv = vec2f(dot(d, frame.light_right.xyz), -dot(d, frame.light_up.xyz))
        / (2.0 * frame.light_eye.w) + 0.5;
    let sum = textureSampleLevel(entry, entry_sampler, uv, 0.0);
    let column = shadow_sum_column(sum, frame.light_eye.w);
    return cumulo_column_depth(column, dot(d, frame.light_direction.xyz));
}
