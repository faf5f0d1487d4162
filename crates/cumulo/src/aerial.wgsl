// cumulo's aerial perspective, for a host's shaders (docs/SKY.md, "The atmosphere"). Include
// this text in a shader, bind the renderer's aerial perspective volume
// (`Renderer::aerial_perspective`: an `rgba16float` 3D texture of 32 slices, with a filtering
// sampler) and pass the view's matrix, its eye, and the atmosphere's kilometres per world unit:
//
//   let air = cumulo_aerial_perspective(aerial_volume, aerial_sampler, clip_from_world, eye,
//                                       km_per_unit, world_position);
//   radiance = radiance * air.a + air.rgb;   // in physical lighting's units, before exposure
//
// The volume holds, over the view's frustum (columns of the screen, 32x32 or with the light
// shafts one per `atmosphere.shaft_pixels` of the target, by 32 slices of distance from the
// eye, slice k ending at 128 ((k + 1) / 32)² km), the light the air between the eye and there
// scatters toward the eye (rgb) and its transmittance (a). With the light shafts, that light
// is what reaches the air past the clouds' shadows, so a host's world shows the shafts in
// front of it and none behind it. It is built for the frame's camera by
// `Renderer::prepare_view` (or the frame before, without it), after the frame's shadow maps.

const CUMULO_AERIAL_SIZE: f32 = 32.0;
const CUMULO_AERIAL_DISTANCE_KM: f32 = 128.0;

// The slices' distance (km) from the eye at share `w` of the volume's depth (growing with the
// square of the distance), and its inverse.
fn cumulo_aerial_distance(w: f32) -> f32 {
    return CUMULO_AERIAL_DISTANCE_KM * w * w;
}

fn cumulo_aerial_depth(km: f32) -> f32 {
    return sqrt(max(km, 0.0) / CUMULO_AERIAL_DISTANCE_KM);
}

// The volume at `ndc` (the view's normalized device coordinates) and `km` from the eye: the
// air's light toward the eye (rgb) and its transmittance (a).
fn cumulo_aerial_at(volume: texture_3d<f32>, volume_sampler: sampler, ndc: vec2f, km: f32) -> vec4f {
    let w = cumulo_aerial_depth(km) * CUMULO_AERIAL_SIZE;
    // Texel centres: slice k (its end's value) at depth k + 0.5.
    let uvw = vec3f(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5, (w - 0.5) / CUMULO_AERIAL_SIZE);
    let air = textureSampleLevel(volume, volume_sampler, saturate(uvw), 0.0);
    // Before the first slice's end, the air fades in from none at the eye.
    let near = saturate(w);
    return vec4f(air.rgb * near, mix(1.0, air.a, near));
}

// The air between `eye` and world point `world` seen by the view `clip_from_world`: its light
// toward the eye (rgb) and its transmittance (a).
fn cumulo_aerial_perspective(
    volume: texture_3d<f32>,
    volume_sampler: sampler,
    clip_from_world: mat4x4f,
    eye: vec3f,
    km_per_unit: f32,
    world: vec3f,
) -> vec4f {
    let clip = clip_from_world * vec4f(world, 1.0);
    let ndc = clip.xy / max(abs(clip.w), 1e-6);
    return cumulo_aerial_at(volume, volume_sampler, ndc, distance(world, eye) * km_per_unit);
}
