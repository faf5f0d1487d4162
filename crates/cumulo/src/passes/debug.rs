//! Debug views of the pipeline's intermediate images (the paper's Figures 2a, 2b, 3 and 5),
//! drawn on the GPU from the renderer's own resources into the target.

use bytemuck::{Pod, Zeroable};

use super::{
    compose, pipeline_layout, shader_module, texture_entry, uniform_entry, QuadPipeline,
    COMMON_WGSL,
};

pub(crate) fn source() -> String {
    compose(&[COMMON_WGSL, include_str!("debug.wgsl")])
}

/// Which intermediate image to show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugView {
    /// The light's position map, world position as color (Figure 2a).
    PositionMap,
    /// The light's depth of the nearest sphere surface (Figure 2b).
    DepthMap,
    /// Every slice of the volume, lit voxels white, inside black (the content of Figure 3).
    Volume,
    /// Slice 0 of the noise texture, gradient as color over a checkerboard (Figure 5).
    Noise,
}

impl DebugView {
    /// Every view, with the name the CLI uses.
    pub const ALL: [(&'static str, DebugView); 4] = [
        ("position-map", DebugView::PositionMap),
        ("depth-map", DebugView::DepthMap),
        ("volume", DebugView::Volume),
        ("noise", DebugView::Noise),
    ];

    fn mode(self) -> u32 {
        match self {
            DebugView::PositionMap => 0,
            DebugView::DepthMap => 1,
            DebugView::Volume => 2,
            DebugView::Noise => 3,
        }
    }
}

/// Keep in sync with `DebugParams` in `debug.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct DebugParamsUniforms {
    mode: u32,
    tiles_per_row: u32,
    target_width: f32,
    target_height: f32,
}

const _: () = assert!(std::mem::size_of::<DebugParamsUniforms>() == 16);

/// The debug pipeline.
pub struct Debug {
    pipeline: wgpu::RenderPipeline,
    inputs_layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
}

/// What the debug views read.
pub struct DebugInputs<'a> {
    /// The light's position map.
    pub position_map: &'a wgpu::TextureView,
    /// The volume, all mips.
    pub volume: &'a wgpu::TextureView,
    /// The noise texture.
    pub noise: &'a wgpu::TextureView,
}

impl Debug {
    /// Creates the pipeline for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Debug::inputs_layout"),
            entries: &[
                texture_entry(0, fragment, wgpu::TextureViewDimension::D2, unfilterable),
                texture_entry(2, fragment, wgpu::TextureViewDimension::D3, unfilterable),
                texture_entry(3, fragment, wgpu::TextureViewDimension::D3, unfilterable),
                uniform_entry(4, fragment),
            ],
        });
        let layout = pipeline_layout(
            device,
            "Debug::pipeline_layout",
            &[frame_layout, &inputs_layout],
        );
        let module = shader_module(device, "Debug::shader", source());
        let pipeline = QuadPipeline {
            label: "Debug::pipeline",
            layout: &layout,
            module: &module,
            fragment_entry: "fs_main",
            vertex_buffers: &[],
            format,
            blend: None,
            depth: None,
        }
        .build(device);
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("Debug::params"),
            size: std::mem::size_of::<DebugParamsUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            pipeline,
            inputs_layout,
            params,
        }
    }

    /// Binds what the views read.
    pub fn bind_inputs(&self, device: &wgpu::Device, inputs: &DebugInputs<'_>) -> wgpu::BindGroup {
        let view = wgpu::BindingResource::TextureView;
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Debug::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: view(inputs.position_map),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: view(inputs.volume),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: view(inputs.noise),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: self.params.as_entire_binding(),
                },
            ],
        })
    }

    /// Draws `view` over the whole target of `width` x `height` pixels.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: [u32; 2],
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        view: DebugView,
        volume_resolution: u32,
    ) {
        let params = DebugParamsUniforms {
            mode: view.mode(),
            tiles_per_row: (volume_resolution as f32).sqrt().ceil() as u32,
            target_width: size[0] as f32,
            target_height: size[1] as f32,
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("Debug::pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        pass.draw(0..3, 0..1);
    }
}
