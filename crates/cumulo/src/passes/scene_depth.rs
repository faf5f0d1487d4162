//! The host scene's depth (view.rs, [`SceneDepth`]) turned into the distance along each
//! pixel's view ray, the one quantity the cloud passes compare with: a compute pass into an
//! `r32float` storage image of the target's size. A depth buffer is unprojected with the frame's
//! own matrices, so standard and reverse-Z, finite and infinite far planes, perspective and
//! orthographic cameras all come out the same.

use super::{compose, pipeline_layout, shader_module, texture_binding, texture_entry};
use crate::error::Error;
use crate::view::{DepthEncoding, SceneDepth};

/// The format of the scene distance image.
pub const SCENE_DISTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

pub(crate) fn source() -> String {
    compose(&[super::COMMON_WGSL, include_str!("scene_depth.wgsl")])
}

/// One pipeline per depth encoding, each made when a frame first needs it (GL cannot compile
/// the depth-buffer one: its GLSL has no `textureLoad` of a depth texture).
pub struct SceneDepthPass {
    module: wgpu::ShaderModule,
    projected: Option<(wgpu::ComputePipeline, wgpu::BindGroupLayout)>,
    view_depth: Option<(wgpu::ComputePipeline, wgpu::BindGroupLayout)>,
}

const WORKGROUP_SIZE: u32 = 8;

impl SceneDepthPass {
    /// Compiles the shader; the pipelines come with their first frame.
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            module: shader_module(device, "SceneDepth::shader", source()),
            projected: None,
            view_depth: None,
        }
    }

    /// Makes the pipeline of `encoding` where it is missing, or says why the device cannot.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        encoding: DepthEncoding,
    ) -> Result<(), Error> {
        let (slot, binding, sample_type, entry) = match encoding {
            DepthEncoding::Projected => (
                &mut self.projected,
                0,
                wgpu::TextureSampleType::Depth,
                "cs_projected",
            ),
            DepthEncoding::ViewDepth => (
                &mut self.view_depth,
                1,
                wgpu::TextureSampleType::Float { filterable: false },
                "cs_view_depth",
            ),
        };
        if slot.is_some() {
            return Ok(());
        }
        // A shader the backend cannot translate is an internal error, a bad layout a
        // validation error.
        let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let compute = wgpu::ShaderStages::COMPUTE;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("SceneDepth::inputs_layout"),
            entries: &[
                texture_entry(
                    binding,
                    compute,
                    wgpu::TextureViewDimension::D2,
                    sample_type,
                ),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: compute,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: SCENE_DISTANCE_FORMAT,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = pipeline_layout(
            device,
            "SceneDepth::pipeline_layout",
            &[frame_layout, &layout],
        );
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("SceneDepth::pipeline"),
            layout: Some(&pipeline_layout),
            module: &self.module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        let errors = [validation, internal].map(|scope| crate::gpu::ready_now(scope.pop()));
        if let Some(error) = errors.into_iter().flatten().flatten().next() {
            return Err(Error::Unsupported {
                what: format!(
                    "reading a {encoding:?} scene depth fails on this backend ({error}); hand \
                     linear view depth (DepthEncoding::ViewDepth) or use Vulkan, Metal, DX12 \
                     or WebGPU"
                ),
            });
        }
        *slot = Some((pipeline, layout));
        Ok(())
    }

    /// Writes the distance image of `depth` into `distance`, with the pipeline that
    /// [`SceneDepthPass::prepare`] made. `frame` must be a frame bind group that does not hold
    /// `distance` itself.
    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        depth: &SceneDepth<'_>,
        distance: &SceneDistanceImage,
    ) {
        let (binding, made) = match depth.encoding {
            DepthEncoding::Projected => (0, &self.projected),
            DepthEncoding::ViewDepth => (1, &self.view_depth),
        };
        let Some((pipeline, layout)) = made else {
            return;
        };
        let aspect = if depth.texture.format().is_depth_stencil_format() {
            wgpu::TextureAspect::DepthOnly
        } else {
            wgpu::TextureAspect::All
        };
        let view = depth.texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("SceneDepth::input"),
            aspect,
            ..Default::default()
        });
        let inputs = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("SceneDepth::inputs"),
            layout,
            entries: &[
                texture_binding(binding, &view),
                texture_binding(2, &distance.view),
            ],
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("SceneDepth::pass"),
            timestamp_writes: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, &inputs, &[]);
        let (width, height) = distance.size;
        pass.dispatch_workgroups(
            width.div_ceil(WORKGROUP_SIZE),
            height.div_ceil(WORKGROUP_SIZE),
            1,
        );
    }
}

/// The scene distance image of one target size, and the frame bind group that holds it.
pub struct SceneDistanceImage {
    /// Its size.
    pub size: (u32, u32),
    /// The render target of [`SceneDepthPass::encode`].
    pub view: wgpu::TextureView,
    /// The frame's uniforms with this image at binding 1, for the cloud passes.
    pub frame_group: wgpu::BindGroup,
}

impl SceneDistanceImage {
    /// An image of `width` x `height` and its frame bind group.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        uniforms: &wgpu::Buffer,
        width: u32,
        height: u32,
    ) -> Self {
        let view = distance_texture(device, width, height).create_view(&Default::default());
        Self {
            size: (width, height),
            frame_group: frame_bind_group(device, frame_layout, uniforms, &view),
            view,
        }
    }
}

/// An `r32float` texture that the scene depth pass writes and the cloud passes read.
pub fn distance_texture(device: &wgpu::Device, width: u32, height: u32) -> wgpu::Texture {
    crate::gpu::texture_2d(
        device,
        "SceneDepth::distance",
        (width, height),
        SCENE_DISTANCE_FORMAT,
        wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
    )
}

/// The frame bind group: the uniforms and a scene distance image (or the placeholder).
pub fn frame_bind_group(
    device: &wgpu::Device,
    frame_layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    distance: &wgpu::TextureView,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("Frame::bind_group"),
        layout: frame_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            texture_binding(1, distance),
        ],
    })
}
