//! Physical lighting, step 3 (docs/PHYSICAL.md): the view march, one full-screen pass that
//! replaces the sky, sun and billboard passes when `lighting = "physical"`. Every view ray
//! crosses the extinction grid with energy-conserving single-scattering integration
//! (Hillaire 2016), a two-lobe Henyey-Greenstein phase and Wrenninge's multiple-scattering
//! octaves, lit by the lighting grid of step 2.

use super::{
    compose, pipeline_layout, sampler_binding, sampler_entry, shader_module, texture_binding,
    texture_entry, QuadPipeline, COMMON_WGSL, FILTERABLE,
};
use crate::volume::GridTexture;

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        include_str!("physical.wgsl"),
    ])
}

/// The pass's pipeline and layout.
pub struct Physical {
    pipeline: wgpu::RenderPipeline,
    /// The march into temporal reuse's layer, with its cloud depth as a second target.
    layer_pipeline: wgpu::RenderPipeline,
    inputs_layout: wgpu::BindGroupLayout,
    grid_sampler: wgpu::Sampler,
}

impl Physical {
    /// Creates the pipeline for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let float = FILTERABLE;
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Physical::inputs_layout"),
            entries: &[
                texture_entry(0, fragment, wgpu::TextureViewDimension::D3, float),
                texture_entry(1, fragment, wgpu::TextureViewDimension::D3, float),
                sampler_entry(2, fragment),
            ],
        });
        let layout = pipeline_layout(
            device,
            "Physical::pipeline_layout",
            &[frame_layout, &inputs_layout],
        );
        let module = shader_module(device, "Physical::shader", source());
        let build = |label, fragment_entry| QuadPipeline {
            label,
            layout: &layout,
            module: &module,
            fragment_entry,
            vertex_buffers: &[],
            format,
            blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
            depth: None,
        };
        let pipeline = build("Physical::pipeline", "fs_main").build(device);
        let layer_pipeline =
            build("Physical::layer_pipeline", "fs_layer_depth").build_with_cloud_depth(device);
        Self {
            pipeline,
            layer_pipeline,
            inputs_layout,
            grid_sampler: super::cloud::volume_sampler(device),
        }
    }

    /// Binds the extinction and lighting grids.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        density: &GridTexture,
        lighting: &GridTexture,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Physical::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                texture_binding(0, &density.view),
                texture_binding(1, &lighting.view),
                sampler_binding(2, &self.grid_sampler),
            ],
        })
    }

    /// Draws the whole target: the march over the background; with `cloud_depth`, the
    /// cloud's depth into the pass's second color attachment as well.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        cloud_depth: bool,
    ) {
        pass.set_pipeline(if cloud_depth {
            &self.layer_pipeline
        } else {
            &self.pipeline
        });
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        pass.draw(0..3, 0..1);
    }
}
