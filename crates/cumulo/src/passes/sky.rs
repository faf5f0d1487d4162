//! The sky and the sun disc (SPEC.md §0, "Sun"): the sky is the clear color of the camera's
//! pass, the sun a camera-facing disc drawn before the clouds (which draw over it). Behind a
//! host's scene the sky is drawn instead where the scene depth has no geometry
//! (`sky_fill.wgsl`), and the sun is hidden by the scene.

use super::{compose, pipeline_layout, shader_module, QuadPipeline, COMMON_WGSL};

pub(crate) fn source() -> String {
    compose(&[COMMON_WGSL, include_str!("sky.wgsl")])
}

pub(crate) fn fill_source() -> String {
    compose(&[COMMON_WGSL, include_str!("sky_fill.wgsl")])
}

/// The sun disc's pipeline, and the sky fill's.
pub struct Sky {
    pipeline: wgpu::RenderPipeline,
    fill: wgpu::RenderPipeline,
}

impl Sky {
    /// Creates the pipeline for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let layout = pipeline_layout(device, "Sky::pipeline_layout", &[frame_layout]);
        let module = shader_module(device, "Sky::shader", source());
        let pipeline = QuadPipeline {
            label: "Sky::pipeline",
            layout: &layout,
            module: &module,
            fragment_entry: "fs_main",
            vertex_buffers: &[],
            format,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            depth: None,
        }
        .build(device);
        let fill_module = shader_module(device, "Sky::fill_shader", fill_source());
        let fill = QuadPipeline {
            label: "Sky::fill",
            layout: &layout,
            module: &fill_module,
            fragment_entry: "fs_main",
            vertex_buffers: &[],
            format,
            blend: None,
            depth: None,
        }
        .build(device);
        Self { pipeline, fill }
    }

    /// Draws the sky color where the frame's scene depth has no geometry.
    pub fn fill(&self, pass: &mut wgpu::RenderPass<'_>, frame: &wgpu::BindGroup) {
        pass.set_pipeline(&self.fill);
        pass.set_bind_group(0, frame, &[]);
        pass.draw(0..6, 0..1);
    }

    /// Draws the sun disc (the pass was cleared to the sky color).
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, frame: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.draw(0..6, 0..1);
    }
}
