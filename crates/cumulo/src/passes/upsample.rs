//! Render scale (`performance.render_scale`): the clouds drawn into a smaller image, then this
//! pass upsamples them into the target, keeping the host's depth edges (upsample.wgsl). Paper
//! lighting's image is its front-to-back accumulation; physical lighting's its view march's
//! linear radiance and coverage, composed with the full-resolution sky here.

use super::{
    compose, pipeline_layout, shader_module, texture_binding, texture_entry, QuadPipeline,
    COMMON_WGSL, PHYSICAL_COMMON_WGSL,
};

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        PHYSICAL_COMMON_WGSL,
        super::atmosphere::ATMOSPHERE_SKY_WGSL,
        super::PHYSICAL_OUTPUT_WGSL,
        include_str!("layer_filter.wgsl"),
        include_str!("upsample.wgsl"),
    ])
}

/// The two pipelines and the layer's layout.
pub struct Upsample {
    paper: wgpu::RenderPipeline,
    physical: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl Upsample {
    /// Creates the pipelines for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        [frame_layout, sky_layout]: [&wgpu::BindGroupLayout; 2],
        format: wgpu::TextureFormat,
    ) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Upsample::layout"),
            entries: &[texture_entry(
                0,
                wgpu::ShaderStages::FRAGMENT,
                wgpu::TextureViewDimension::D2,
                wgpu::TextureSampleType::Float { filterable: false },
            )],
        });
        let pipeline_layout = pipeline_layout(
            device,
            "Upsample::pipeline_layout",
            &[frame_layout, &layout, sky_layout],
        );
        let module = shader_module(device, "Upsample::shader", source());
        let build = |label, fragment_entry| {
            QuadPipeline {
                label,
                layout: &pipeline_layout,
                module: &module,
                fragment_entry,
                vertex_buffers: &[],
                format,
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                depth: None,
            }
            .build(device)
        };
        Self {
            paper: build("Upsample::paper", "fs_paper"),
            physical: build("Upsample::physical", "fs_physical"),
            layout,
        }
    }

    /// Binds the smaller image.
    pub fn bind(&self, device: &wgpu::Device, layer: &wgpu::TextureView) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Upsample::layer"),
            layout: &self.layout,
            entries: &[texture_binding(0, layer)],
        })
    }

    /// Draws the upsampled clouds into the pass's target.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        [frame, layer, sky]: [&wgpu::BindGroup; 3],
        physical: bool,
    ) {
        pass.set_pipeline(if physical {
            &self.physical
        } else {
            &self.paper
        });
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, layer, &[]);
        pass.set_bind_group(2, sky, &[]);
        pass.draw(0..3, 0..1);
    }
}
