// cumulo's cloud shadow, for a host's shaders (docs/INTEGRATION.md). Include this text in a
// shader and bind the renderer's shadow map (`Renderer::cloud_shadow`, an `rgba32float`
// texture, read with textureLoad: no sampler) and its `map_from_world` matrix.
//
//   let sunlight = cumulo_cloud_transmittance(cloud_shadow_map, cloud_shadow.map_from_world,
//                                             world_position);
//
// Each texel holds a column toward the sun: its optical depth, and the light depths where the
// cloud starts and ends. A point before the cloud gets 1, a point below it the column's
// transmittance, a point inside it a share that grows linearly through the cloud.

// The optical depth of one column down to light depth `depth`.
fn cumulo_column_depth(column: vec4f, depth: f32) -> f32 {
    if column.x <= 0.0 {
        return 0.0;
    }
    let through = clamp((depth - column.y) / max(column.z - column.y, 1e-4), 0.0, 1.0);
    return column.x * through;
}

// The share of the sunlight that reaches world point `world` through the clouds, in [0, 1].
fn cumulo_cloud_transmittance(
    shadow_map: texture_2d<f32>,
    map_from_world: mat4x4f,
    world: vec3f,
) -> f32 {
    let p = map_from_world * vec4f(world, 1.0);
    let size = vec2i(textureDimensions(shadow_map));
    let texel = p.xy * vec2f(size) - 0.5;
    let base = vec2i(floor(texel));
    let f = texel - floor(texel);
    var tau = 0.0;
    for (var corner = 0; corner < 4; corner++) {
        let offset = vec2i(corner & 1, corner >> 1u);
        let c = clamp(base + offset, vec2i(0), size - 1);
        let w = select(1.0 - f.x, f.x, offset.x == 1) * select(1.0 - f.y, f.y, offset.y == 1);
        tau += w * cumulo_column_depth(textureLoad(shadow_map, c, 0), p.z);
    }
    return exp(-tau);
}
