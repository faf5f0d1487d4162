// cumulo-bevy's StandardMaterial extension: StandardMaterial's forward fragment, with the
// directional light scaled by the clouds' transmittance toward the sun at the fragment
// (cumulo's shadow map of this frame, read through cumulo's own lookup), and the lit colour
// seen through cumulo's air (its aerial perspective volume, read through cumulo's own lookup).

import bevy_pbr::render::{
    pbr_fragment::pbr_input_from_standard_material,
    pbr_functions::{alpha_discard, apply_pbr_lighting, main_pass_post_lighting_processing},
    forward_io::{VertexOutput, FragmentOutput},
    mesh_view_bindings::view,
};
import cumulo_bevy::cumulo_shadow::cumulo_cloud_transmittance;
import cumulo_bevy::cumulo_aerial::cumulo_aerial_perspective;

struct CloudShadow {
    // World to map space (`cumulo::shadow::map_from_world`).
    map_from_world: mat4x4<f32>,
    // How much of the clouds' shadow applies (1: all of it).
    strength: f32,
    // 1 where the plugin has a shadow map this frame, else 0.
    in_use: f32,
    // cumulo's air: km per world unit, 1 where the plugin has a volume this frame, the
    // clouds' exposure, unused.
    air: vec4<f32>,
}

@group(constants::MATERIAL_BIND_GROUP) @binding(100)
var<uniform> cloud_shadow: CloudShadow;
@group(constants::MATERIAL_BIND_GROUP) @binding(101)
var cloud_shadow_map: texture_2d<f32>;
@group(constants::MATERIAL_BIND_GROUP) @binding(102)
var cloud_air: texture_3d<f32>;
@group(constants::MATERIAL_BIND_GROUP) @binding(103)
var cloud_air_sampler: sampler;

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
    if cloud_shadow.air.y > 0.5 {
        let air = cumulo_aerial_perspective(cloud_air, cloud_air_sampler, view.clip_from_world,
            view.world_position, cloud_shadow.air.x, pbr_input.world_position.xyz);
        out.color = vec4(out.color.rgb * air.a + air.rgb * cloud_shadow.air.z, out.color.a);
    }
    out.color = main_pass_post_lighting_processing(pbr_input, out.color);
    return out;
}
