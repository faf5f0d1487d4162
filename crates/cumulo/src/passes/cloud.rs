//! Voxel cone tracing and the soft-particle noise fog (SPEC.md §2, §3, §4): the billboards,
//! facing the camera, each lit by a cone traced toward the sun through the mipmapped volume (or
//! read from the light volume) and shaped by the noise.
//!
//! Two ways to blend them, the same picture within rounding:
//! - the first implementation: sorted back to front, alpha-blended over the sky in the target;
//! - `performance.early_termination`: sorted front to back into a float accumulation image,
//!   in batches; before each batch the frame snapshots the accumulated opacity, and a fragment
//!   of a pixel that is already opaque stops before any shading. `composite.rs` then lays the
//!   image over the sky.

use super::{
    compose, pipeline_layout, sampler_binding, sampler_entry, shader_module,
    sphere_instance_layout, texture_binding, texture_entry, QuadPipeline, ACCUMULATION_FORMAT,
    COMMON_WGSL, CONE_TRACE_WGSL, FILTERABLE, NOISE_OCTAVES_WGSL,
};

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        crate::shadow::WGSL,
        super::SHADOW_SUM_WGSL,
        super::BETWEEN_CLOUDS_WGSL,
        CONE_TRACE_WGSL,
        NOISE_OCTAVES_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        super::atmosphere::ATMOSPHERE_SKY_WGSL,
        include_str!("cloud.wgsl"),
    ])
}

/// Blends premultiplied fragments *under* what is already accumulated (front to back).
const UNDER: wgpu::BlendComponent = wgpu::BlendComponent {
    src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
    dst_factor: wgpu::BlendFactor::One,
    operation: wgpu::BlendOperation::Add,
};

/// The noise's sampler: linear, repeating (SPEC.md §3).
pub(crate) fn noise_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    linear_sampler(device, "noise_sampler", wgpu::AddressMode::Repeat)
}

/// The volume's sampler: linear in space and between mips, clamped to the edge outside the
/// volume (SPEC.md §2).
pub(crate) fn volume_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    linear_sampler(device, "volume_sampler", wgpu::AddressMode::ClampToEdge)
}

fn linear_sampler(
    device: &wgpu::Device,
    label: &str,
    address_mode: wgpu::AddressMode,
) -> wgpu::Sampler {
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
}

/// The pass's pipelines and layouts.
pub struct Cloud {
    back_to_front: wgpu::RenderPipeline,
    front_to_back: wgpu::RenderPipeline,
    /// Front to back with the cloud depth image of temporal reuse as a second target.
    front_to_back_depth: wgpu::RenderPipeline,
    inputs_layout: wgpu::BindGroupLayout,
    snapshot_layout: wgpu::BindGroupLayout,
    volume_sampler: wgpu::Sampler,
    noise_sampler: wgpu::Sampler,
}

/// How [`Cloud::draw`] blends its billboards.
#[derive(Clone, Copy)]
pub enum Blending<'a> {
    /// Back to front over the target (the first implementation).
    BackToFront,
    /// Front to back into the accumulation image, skipping the pixels this bind group's
    /// opacity snapshot marks opaque.
    FrontToBack(&'a wgpu::BindGroup),
    /// As `FrontToBack`, and the cloud's depth into the pass's second color attachment.
    FrontToBackWithDepth(&'a wgpu::BindGroup),
}

impl Cloud {
    /// Creates the pipelines for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        [frame_layout, sky_layout]: [&wgpu::BindGroupLayout; 2],
        format: wgpu::TextureFormat,
    ) -> Self {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let float = FILTERABLE;
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Cloud::inputs_layout"),
            entries: &[
                texture_entry(0, fragment, wgpu::TextureViewDimension::D3, float),
                sampler_entry(1, fragment),
                texture_entry(2, fragment, wgpu::TextureViewDimension::D3, float),
                sampler_entry(3, fragment),
                texture_entry(4, fragment, wgpu::TextureViewDimension::D3, float),
                texture_entry(5, fragment, wgpu::TextureViewDimension::D3, float),
                texture_entry(6, fragment, wgpu::TextureViewDimension::D2, float),
            ],
        });
        let snapshot_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Cloud::snapshot_layout"),
            entries: &[texture_entry(
                0,
                fragment,
                wgpu::TextureViewDimension::D2,
                wgpu::TextureSampleType::Float { filterable: false },
            )],
        });
        let module = shader_module(device, "Cloud::shader", source());
        let back_to_front_layout = pipeline_layout(
            device,
            "Cloud::back_to_front_layout",
            &[frame_layout, &inputs_layout, sky_layout],
        );
        let back_to_front = QuadPipeline {
            label: "Cloud::back_to_front",
            layout: &back_to_front_layout,
            module: &module,
            fragment_entry: "fs_main",
            vertex_buffers: &[Some(sphere_instance_layout())],
            format,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            depth: None,
        }
        .build(device);
        let front_to_back_layout = pipeline_layout(
            device,
            "Cloud::front_to_back_layout",
            &[frame_layout, &inputs_layout, sky_layout, &snapshot_layout],
        );
        let instances = [Some(sphere_instance_layout())];
        let front_to_back_pipeline = |label, fragment_entry| QuadPipeline {
            label,
            layout: &front_to_back_layout,
            module: &module,
            fragment_entry,
            vertex_buffers: &instances,
            format: ACCUMULATION_FORMAT,
            blend: Some(wgpu::BlendState {
                color: UNDER,
                alpha: UNDER,
            }),
            depth: None,
        };
        let front_to_back =
            front_to_back_pipeline("Cloud::front_to_back", "fs_front_to_back").build(device);
        let front_to_back_depth =
            front_to_back_pipeline("Cloud::front_to_back_depth", "fs_front_to_back_depth")
                .build_with_cloud_depth(device);
        Self {
            back_to_front,
            front_to_back,
            front_to_back_depth,
            inputs_layout,
            snapshot_layout,
            volume_sampler: volume_sampler(device),
            noise_sampler: noise_sampler(device),
        }
    }

    /// Binds the volume, the noise, the light volume and the fog volume.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        volume: &wgpu::TextureView,
        noise: &wgpu::TextureView,
        light_volume: &wgpu::TextureView,
        fog_volume: &wgpu::TextureView,
        entry_light: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Cloud::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                texture_binding(0, volume),
                sampler_binding(1, &self.volume_sampler),
                texture_binding(2, noise),
                sampler_binding(3, &self.noise_sampler),
                texture_binding(4, light_volume),
                texture_binding(5, fog_volume),
                texture_binding(6, entry_light),
            ],
        })
    }

    /// Binds the opacity snapshot of the front-to-back accumulation.
    pub fn bind_snapshot(
        &self,
        device: &wgpu::Device,
        snapshot: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Cloud::snapshot_bind_group"),
            layout: &self.snapshot_layout,
            entries: &[texture_binding(0, snapshot)],
        })
    }

    /// Draws the billboards `instances` of `spheres`, already sorted in the order `blending`
    /// needs, seen through the air of `sky` (the atmosphere's group, `atmosphere_sky.wgsl`).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        sky: &wgpu::BindGroup,
        spheres: &wgpu::Buffer,
        instances: std::ops::Range<u32>,
        blending: Blending<'_>,
    ) {
        if instances.is_empty() {
            return;
        }
        match blending {
            Blending::BackToFront => pass.set_pipeline(&self.back_to_front),
            Blending::FrontToBack(snapshot) => {
                pass.set_pipeline(&self.front_to_back);
                pass.set_bind_group(3, snapshot, &[]);
            }
            Blending::FrontToBackWithDepth(snapshot) => {
                pass.set_pipeline(&self.front_to_back_depth);
                pass.set_bind_group(3, snapshot, &[]);
            }
        }
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        pass.set_bind_group(2, sky, &[]);
        pass.set_vertex_buffer(0, spheres.slice(..));
        pass.draw(0..6, instances);
    }
}
