//! The sky and the sun disc (SPEC.md §0, "Sun"): the sky is the clear color of the camera's
//! pass, the sun a camera-facing disc drawn before the clouds (which draw over it). Where the
//! atmosphere is drawn, or behind a host's scene, the sky is drawn instead by a full-screen
//! pass where the scene depth has no geometry (`sky_fill.wgsl`): the atmosphere's per pixel,
//! or the clear color; the sun is hidden by the scene.

use super::{compose, pipeline_layout, shader_module, QuadPipeline, COMMON_WGSL};

pub(crate) fn source() -> String {
    compose(&[COMMON_WGSL, include_str!("sky.wgsl")])
}

pub(crate) fn fill_source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        super::atmosphere::ATMOSPHERE_SKY_WGSL,
        include_str!("sky_fill.wgsl"),
    ])
}

/// The sun disc's pipeline, and the sky fill's.
pub struct Sky {
    pipeline: wgpu::RenderPipeline,
    fill: wgpu::RenderPipeline,
    /// The fill's empty group 1.
    empty: wgpu::BindGroup,
}

impl Sky {
    /// Creates the pipeline for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        [frame_layout, sky_layout]: [&wgpu::BindGroupLayout; 2],
        format: wgpu::TextureFormat,
    ) -> Self {
        let layout = pipeline_layout(device, "Sky::pipeline_layout", &[frame_layout]);
        // Group 1 is empty (the atmosphere's group is 2 in every pass that draws the sky).
        let empty_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Sky::empty_layout"),
            entries: &[],
        });
        let empty = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Sky::empty"),
            layout: &empty_layout,
            entries: &[],
        });
        let fill_layout = pipeline_layout(
            device,
            "Sky::fill_layout",
            &[frame_layout, &empty_layout, sky_layout],
        );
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
            layout: &fill_layout,
            module: &fill_module,
            fragment_entry: "fs_main",
            vertex_buffers: &[],
            format,
            blend: None,
            depth: None,
        }
        .build(device);
        Self {
            pipeline,
            fill,
            empty,
        }
    }

    /// Draws the sky where the frame's scene depth has no geometry: the atmosphere's (`sky`,
    /// its tables' group) where it is drawn, else the sky color.
    pub fn fill(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        frame: &wgpu::BindGroup,
        sky: &wgpu::BindGroup,
    ) {
        pass.set_pipeline(&self.fill);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, &self.empty, &[]);
        pass.set_bind_group(2, sky, &[]);
        pass.draw(0..6, 0..1);
    }

    /// Draws the sun disc (the pass was cleared to the sky color).
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, frame: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.draw(0..6, 0..1);
    }
}
