//! The last step of `performance.early_termination`: the front-to-back accumulation image
//! (premultiplied color and coverage) laid over the sky and sun already drawn in the target.
//! "Over" of the front-to-back sum equals the back-to-front blend of SPEC.md §4, so the
//! picture is the first implementation's within rounding (the accumulation is `rgba16float`,
//! where the first implementation rounds to the target's precision after every billboard).

use super::{compose, pipeline_layout, shader_module, texture_entry, QuadPipeline};

pub(crate) fn source() -> String {
    compose(&[include_str!("composite.wgsl")])
}

/// The composite's pipelines (premultiplied, and straight for a transparent layer of straight
/// alpha) and layout.
pub struct Composite {
    pipeline: wgpu::RenderPipeline,
    straight: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl Composite {
    /// Creates the pipeline for targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Composite::layout"),
            entries: &[texture_entry(
                0,
                wgpu::ShaderStages::FRAGMENT,
                wgpu::TextureViewDimension::D2,
                wgpu::TextureSampleType::Float { filterable: false },
            )],
        });
        let pipeline_layout = pipeline_layout(device, "Composite::pipeline_layout", &[&layout]);
        let module = shader_module(device, "Composite::shader", source());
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
            pipeline: build("Composite::pipeline", "fs_main"),
            straight: build("Composite::straight", "fs_straight"),
            layout,
        }
    }

    /// Binds the accumulation image.
    pub fn bind(&self, device: &wgpu::Device, accumulation: &wgpu::TextureView) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Composite::bind_group"),
            layout: &self.layout,
            entries: &[super::texture_binding(0, accumulation)],
        })
    }

    /// Draws the accumulation image over the target; with `straight`, divided by its coverage
    /// (into a target cleared to transparent).
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        accumulation: &wgpu::BindGroup,
        straight: bool,
    ) {
        pass.set_pipeline(if straight {
            &self.straight
        } else {
            &self.pipeline
        });
        pass.set_bind_group(0, accumulation, &[]);
        pass.draw(0..3, 0..1);
    }
}
