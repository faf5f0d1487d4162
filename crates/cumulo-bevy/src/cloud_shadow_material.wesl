// cumulo-bevy's StandardMaterial extension: StandardMaterial's forward fragment, with the
// directional light scaled by the clouds' transmittance toward the sun at the fragment
// (cumulo's shadow map of this frame, read through cumulo's own lookup).

import bevy_pbr::render::{
    pbr_fragment::pbr_input_from_standard_material,
    pbr_functions::{alpha_discard, apply_pbr_lighting, main_pass_post_lighting_processing},
    forward_io::{VertexOutput, FragmentOutput},
};
import cumulo_bevy::cumulo_shadow::cumulo_cloud_transmittance;

struct CloudShadow {
    // World to map space (`cumulo::shadow::map_from_world`).
    map_from_world: mat4x4<f32>,
    // How much of the clouds' shadow applies (1: all of it).
    strength: f32,
    // 1 where the plugin has a shadow map this frame, else 0.
    in_use: f32,
}

@group(constants::MATERIAL_BIND_GROUP) @binding(100)
var<uniform> cloud_shadow: CloudShadow;
@group(constants::MATERIAL_BIND_GROUP) @binding(101)
var cloud_shadow_map: texture_2d<f32>;

@fragment
fn fragment(
    in: VertexOutput,
    @builtin(front_facing) is_front: bool,
) -> FragmentOutput {
    var pbr_input = pbr_input_from_standard_material(in, is_front);
    pbr_input.material.base_color = alpha_discard(
        pbr_input.material.flags,
        pbr_input.material.alpha_cutoff,
        pbr_input.material.base_color
    );
    let sunlight = cumulo_cloud_transmittance(
        cloud_shadow_map,
        cloud_shadow.map_from_world,
        pbr_input.world_position.xyz,
    );
    let share = clamp(cloud_shadow.strength * cloud_shadow.in_use, 0.0, 1.0);
    pbr_input.directional_shadow_factor *= mix(1.0, sunlight, share);

    var out: FragmentOutput;
    out.color = apply_pbr_lighting(pbr_input);
    out.color = main_pass_post_lighting_processing(pbr_input, out.color);
    return out;
}
