//! Voxel cone tracing and the soft-particle noise fog (SPEC.md §2, §3, §4): the billboards,
//! facing the camera and sorted back to front, each lit by a cone traced toward the sun through
//! the mipmapped volume and shaped by the noise, alpha-blended over the sky.

use super::{
    compose, pipeline_layout, shader_module, sphere_instance_layout, texture_entry, QuadPipeline,
    COMMON_WGSL,
};

pub(crate) fn source() -> String {
    compose(&[COMMON_WGSL, include_str!("cloud.wgsl")])
}

/// The pass's pipeline and layout.
pub struct Cloud {
    pipeline: wgpu::RenderPipeline,
    inputs_layout: wgpu::BindGroupLayout,
    volume_sampler: wgpu::Sampler,
    noise_sampler: wgpu::Sampler,
}

impl Cloud {
    /// Creates the pipeline for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let float = wgpu::TextureSampleType::Float { filterable: true };
        let sampler_entry = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: fragment,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        };
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Cloud::inputs_layout"),
            entries: &[
                texture_entry(0, fragment, wgpu::TextureViewDimension::D3, float),
                sampler_entry(1),
                texture_entry(2, fragment, wgpu::TextureViewDimension::D3, float),
                sampler_entry(3),
            ],
        });
        let layout = pipeline_layout(
            device,
            "Cloud::pipeline_layout",
            &[frame_layout, &inputs_layout],
        );
        let module = shader_module(device, "Cloud::shader", source());
        let pipeline = QuadPipeline {
            label: "Cloud::pipeline",
            layout: &layout,
            module: &module,
            vertex_buffers: &[Some(sphere_instance_layout())],
            format,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            depth: None,
        }
        .build(device);
        let linear = |label, address_mode| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: address_mode,
                address_mode_v: address_mode,
                address_mode_w: address_mode,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                mipmap_filter: wgpu::MipmapFilterMode::Linear,
                ..Default::default()
            })
        };
        Self {
            pipeline,
            inputs_layout,
            // Samples outside the volume clamp to the edge (SPEC.md §2).
            volume_sampler: linear("Cloud::volume_sampler", wgpu::AddressMode::ClampToEdge),
            // The noise repeats (SPEC.md §3).
            noise_sampler: linear("Cloud::noise_sampler", wgpu::AddressMode::Repeat),
        }
    }

    /// Binds the volume and the noise.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        volume: &wgpu::TextureView,
        noise: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Cloud::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(volume),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.volume_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(noise),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(&self.noise_sampler),
                },
            ],
        })
    }

    /// Draws `count` camera-facing billboards, already sorted back to front in `spheres`.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        spheres: &wgpu::Buffer,
        count: u32,
    ) {
        if count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        pass.set_vertex_buffer(0, spheres.slice(..));
        pass.draw(0..6, 0..count);
    }
}
