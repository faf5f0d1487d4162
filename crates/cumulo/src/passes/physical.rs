//! Physical lighting, step 3 (docs/PHYSICAL.md): the view march, one full-screen pass that
//! replaces the sky, sun and billboard passes when `lighting = "physical"`. Every view ray
//! crosses the extinction grid with energy-conserving single-scattering integration
//! (Hillaire 2016), a two-lobe Henyey-Greenstein phase and Wrenninge's multiple-scattering
//! octaves, lit by the lighting grid of step 2. The march goes through one cloud, or through
//! up to [`MAX_JOINT`] clouds whose boxes meet, jointly: each member's own steps, taken in
//! the order of their distance along the ray (`march_order.rs`, physical_joint.wgsl).

use super::{
    compose, pipeline_layout, sampler_binding, sampler_entry, shader_module, texture_binding,
    texture_entry, uniform_entry, QuadPipeline, COMMON_WGSL, FILTERABLE,
};
use crate::march_order::MAX_JOINT;
use crate::volume::GridTexture;

/// The march through one cloud.
pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        super::atmosphere::ATMOSPHERE_SKY_WGSL,
        super::PHYSICAL_OUTPUT_WGSL,
        include_str!("physical_one.wgsl"),
        include_str!("physical.wgsl"),
    ])
}

/// The joint march through up to [`MAX_JOINT`] clouds.
pub(crate) fn joint_source() -> String {
    compose(&[
        &format!("const MAX_JOINT: u32 = {MAX_JOINT}u;\n"),
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        super::atmosphere::ATMOSPHERE_SKY_WGSL,
        super::PHYSICAL_OUTPUT_WGSL,
        include_str!("physical_joint.wgsl"),
        include_str!("physical.wgsl"),
    ])
}

/// One member of a joint march, as `physical_joint.wgsl`'s `Member`: its box in world units,
/// its grids' resolution and the length of a step through it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct JointMember {
    /// The box's low corner; w: the grids' resolution.
    pub box_min: [f32; 4],
    /// The box's high corner; w: the step length (the diagonal over the steps per diagonal).
    pub box_max: [f32; 4],
}

/// A joint march's uniforms, as `physical_joint.wgsl`'s `Members`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct JointMembers {
    /// x: how many members.
    pub count: [u32; 4],
    /// The members; those past `count` are ignored.
    pub member: [JointMember; MAX_JOINT],
}

/// One march shader's pipelines over a full-screen triangle, premultiplied over the target:
/// into the target, and into temporal reuse's layer with its cloud depth as a second target.
struct MarchPipelines {
    pipeline: wgpu::RenderPipeline,
    layer_pipeline: wgpu::RenderPipeline,
}

impl MarchPipelines {
    /// The pipelines of `source` with bind groups `frame_layout`, `inputs_layout` and the
    /// atmosphere's `sky_layout`.
    fn new(
        device: &wgpu::Device,
        label: &str,
        [frame_layout, inputs_layout, sky_layout]: [&wgpu::BindGroupLayout; 3],
        source: String,
        format: wgpu::TextureFormat,
    ) -> Self {
        let layout = pipeline_layout(
            device,
            &format!("{label}::pipeline_layout"),
            &[frame_layout, inputs_layout, sky_layout],
        );
        let module = shader_module(device, &format!("{label}::shader"), source);
        let (main, layer) = (
            format!("{label}::pipeline"),
            format!("{label}::layer_pipeline"),
        );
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
        Self {
            pipeline: build(&main, "fs_main").build(device),
            layer_pipeline: build(&layer, "fs_layer_depth").build_with_cloud_depth(device),
        }
    }

    /// Draws the pass's scissor: the march over the target; with `cloud_depth`, the clouds'
    /// depth into the pass's second color attachment as well.
    fn draw(&self, pass: &mut wgpu::RenderPass<'_>, groups: MarchGroups<'_>, cloud_depth: bool) {
        pass.set_pipeline(if cloud_depth {
            &self.layer_pipeline
        } else {
            &self.pipeline
        });
        pass.set_bind_group(0, groups.frame, &[]);
        pass.set_bind_group(1, groups.inputs, &[]);
        pass.set_bind_group(2, groups.sky, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// The bind groups a march draws with: the frame's (group 0), its grids' (1) and the
/// atmosphere's sky (2, `AtmosphereTables::sky_group`).
#[derive(Clone, Copy)]
pub struct MarchGroups<'a> {
    /// The frame's uniforms and scene distance.
    pub frame: &'a wgpu::BindGroup,
    /// The grids, from [`Physical::bind_inputs`] or [`Physical::bind_joint`].
    pub inputs: &'a wgpu::BindGroup,
    /// The atmosphere's tables.
    pub sky: &'a wgpu::BindGroup,
}

/// The joint march's pipelines and the layout of its inputs.
struct JointPipelines {
    march: MarchPipelines,
    inputs_layout: wgpu::BindGroupLayout,
}

/// The pass's pipeline and layout.
pub struct Physical {
    /// The march through one cloud.
    march: MarchPipelines,
    inputs_layout: wgpu::BindGroupLayout,
    grid_sampler: wgpu::Sampler,
    /// Where this format's target takes joint marches (the radiance image's).
    joint: Option<JointPipelines>,
}

impl Physical {
    /// Creates the pipelines for targets of `format`, with the joint march's where `joint`.
    pub fn new(
        device: &wgpu::Device,
        [frame_layout, sky_layout]: [&wgpu::BindGroupLayout; 2],
        format: wgpu::TextureFormat,
        joint: bool,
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
        Self {
            march: MarchPipelines::new(
                device,
                "Physical",
                [frame_layout, &inputs_layout, sky_layout],
                source(),
                format,
            ),
            inputs_layout,
            grid_sampler: super::cloud::volume_sampler(device),
            joint: joint.then(|| JointPipelines::new(device, [frame_layout, sky_layout], format)),
        }
    }

    /// Binds a joint march's members (`uniforms`, a [`JointMembers`]) and the atlas their
    /// grids were copied into; `None` where this format has no joint march.
    pub fn bind_joint(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        atlas: &JointAtlas,
    ) -> Option<wgpu::BindGroup> {
        let joint = self.joint.as_ref()?;
        Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Physical::joint_inputs_bind_group"),
            layout: &joint.inputs_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                sampler_binding(1, &self.grid_sampler),
                texture_binding(2, &atlas.density_view),
                texture_binding(3, &atlas.lighting_view),
            ],
        }))
    }

    /// Draws a joint march (inputs from [`Physical::bind_joint`]) over the pass's scissor,
    /// as [`Physical::draw`] does one cloud's.
    pub fn draw_joint(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        groups: MarchGroups<'_>,
        cloud_depth: bool,
    ) {
        if let Some(joint) = &self.joint {
            joint.march.draw(pass, groups, cloud_depth);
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
        groups: MarchGroups<'_>,
        cloud_depth: bool,
    ) {
        self.march.draw(pass, groups, cloud_depth);
    }
}

impl JointPipelines {
    fn new(
        device: &wgpu::Device,
        [frame_layout, sky_layout]: [&wgpu::BindGroupLayout; 2],
        format: wgpu::TextureFormat,
    ) -> Self {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let d3 = wgpu::TextureViewDimension::D3;
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Physical::joint_inputs_layout"),
            entries: &[
                uniform_entry(0, fragment),
                sampler_entry(1, fragment),
                texture_entry(2, fragment, d3, FILTERABLE),
                texture_entry(3, fragment, d3, FILTERABLE),
            ],
        });
        Self {
            march: MarchPipelines::new(
                device,
                "Physical::joint",
                [frame_layout, &inputs_layout, sky_layout],
                joint_source(),
                format,
            ),
            inputs_layout,
        }
    }
}

/// The largest grid a joint march takes (the atlases of eight 64³ slots hold 36 MiB); clouds
/// finer than this are marched one by one.
pub const JOINT_ATLAS_RESOLUTION: u32 = 64;

/// The atlases a joint march samples its members' grids from: the extinction grids of
/// [`MAX_JOINT`] members (`R x R x MAX_JOINT R`, member k at z = k R) and their stacked
/// lighting grids (`R x R x 2 MAX_JOINT R`, member k at z = 2k R), each from its slot's corner
/// (one texture per kind, so the march samples one place whatever the member). Reused by every
/// joint march of a frame in turn: each copies its members in before it draws.
pub struct JointAtlas {
    /// The slots' resolution: the largest member grid's.
    pub resolution: u32,
    density: wgpu::Texture,
    density_view: wgpu::TextureView,
    lighting: wgpu::Texture,
    lighting_view: wgpu::TextureView,
}

impl JointAtlas {
    /// Atlases of slots of `resolution` texels per side.
    pub fn new(device: &wgpu::Device, resolution: u32) -> Self {
        let make = |label, format, stack: u32| {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: resolution,
                    height: resolution,
                    depth_or_array_layers: resolution * stack,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D3,
                format,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            (texture, view)
        };
        let slots = MAX_JOINT as u32;
        let (density, density_view) = make(
            "Physical::joint_density_atlas",
            wgpu::TextureFormat::R16Float,
            slots,
        );
        let (lighting, lighting_view) = make(
            "Physical::joint_lighting_atlas",
            wgpu::TextureFormat::Rgba16Float,
            2 * slots,
        );
        Self {
            resolution,
            density,
            density_view,
            lighting,
            lighting_view,
        }
    }

    /// Copies member `slot`'s grids (at most [`JointAtlas::resolution`] per side) into its
    /// slots.
    pub fn copy_in(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: u32,
        density: &GridTexture,
        lighting: &GridTexture,
    ) {
        let r = self.resolution;
        for (grid, atlas, z) in [
            (density, &self.density, slot * r),
            (lighting, &self.lighting, 2 * slot * r),
        ] {
            encoder.copy_texture_to_texture(
                grid.texture.as_image_copy(),
                wgpu::TexelCopyTextureInfo {
                    texture: atlas,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: 0, z },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width: grid.resolution,
                    height: grid.resolution,
                    depth_or_array_layers: grid.depth,
                },
            );
        }
    }

    /// Bytes of GPU memory the atlases hold.
    pub fn gpu_bytes(&self) -> u64 {
        let texels = u64::from(self.resolution).pow(3) * MAX_JOINT as u64;
        texels * 2 + 2 * texels * 8
    }
}
