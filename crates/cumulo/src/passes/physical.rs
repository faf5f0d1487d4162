//! Physical lighting, step 3 (docs/PHYSICAL.md): the view march, one full-screen pass that
//! replaces the sky, sun and billboard passes when `lighting = "physical"`. Every view ray
//! crosses the extinction grid with energy-conserving single-scattering integration
//! (Hillaire 2016), a two-lobe Henyey-Greenstein phase and Wrenninge's multiple-scattering
//! octaves, lit by the lighting grid of step 2. The march goes through one cloud, or through
//! up to [`MAX_JOINT`] clouds whose boxes meet, jointly (`march_order.rs`).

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
        include_str!("physical_one.wgsl"),
        include_str!("physical.wgsl"),
    ])
}

/// The joint march through up to [`MAX_JOINT`] clouds.
pub(crate) fn joint_source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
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

/// The joint march's pipelines: into the target, and into temporal reuse's layer with its
/// cloud depth.
struct JointPipelines {
    pipeline: wgpu::RenderPipeline,
    layer_pipeline: wgpu::RenderPipeline,
    inputs_layout: wgpu::BindGroupLayout,
}

/// The pass's pipeline and layout.
pub struct Physical {
    pipeline: wgpu::RenderPipeline,
    /// The march into temporal reuse's layer, with its cloud depth as a second target.
    layer_pipeline: wgpu::RenderPipeline,
    inputs_layout: wgpu::BindGroupLayout,
    grid_sampler: wgpu::Sampler,
    /// Where this format's target takes joint marches (the radiance image's).
    joint: Option<JointPipelines>,
}

impl Physical {
    /// Creates the pipelines for targets of `format`, with the joint march's where `joint`.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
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
            joint: joint.then(|| JointPipelines::new(device, frame_layout, format)),
        }
    }

    /// Binds a joint march's members (`uniforms`, a [`JointMembers`]) and their extinction and
    /// lighting grids, in the members' order; `None` where this format has no joint march or
    /// no grids are given. Slots past the grids given repeat the first (the shader skips them).
    pub fn bind_joint(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        grids: &[(&GridTexture, &GridTexture)],
    ) -> Option<wgpu::BindGroup> {
        let joint = self.joint.as_ref()?;
        let &first = grids.first()?;
        let grid = |k: usize| grids.get(k).copied().unwrap_or(first);
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            sampler_binding(1, &self.grid_sampler),
        ];
        for k in 0..MAX_JOINT {
            entries.push(texture_binding(2 + k as u32, &grid(k).0.view));
            entries.push(texture_binding(2 + (MAX_JOINT + k) as u32, &grid(k).1.view));
        }
        Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Physical::joint_inputs_bind_group"),
            layout: &joint.inputs_layout,
            entries: &entries,
        }))
    }

    /// Draws a joint march (inputs from [`Physical::bind_joint`]) over the pass's scissor,
    /// as [`Physical::draw`] does one cloud's.
    pub fn draw_joint(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        cloud_depth: bool,
    ) {
        let Some(joint) = &self.joint else {
            return;
        };
        pass.set_pipeline(if cloud_depth {
            &joint.layer_pipeline
        } else {
            &joint.pipeline
        });
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        pass.draw(0..3, 0..1);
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

impl JointPipelines {
    fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let d3 = wgpu::TextureViewDimension::D3;
        let mut entries = vec![uniform_entry(0, fragment), sampler_entry(1, fragment)];
        entries.extend(
            (0..2 * MAX_JOINT as u32).map(|k| texture_entry(2 + k, fragment, d3, FILTERABLE)),
        );
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Physical::joint_inputs_layout"),
            entries: &entries,
        });
        let layout = pipeline_layout(
            device,
            "Physical::joint_pipeline_layout",
            &[frame_layout, &inputs_layout],
        );
        let module = shader_module(device, "Physical::joint_shader", joint_source());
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
            pipeline: build("Physical::joint_pipeline", "fs_main").build(device),
            layer_pipeline: build("Physical::joint_layer_pipeline", "fs_layer_depth")
                .build_with_cloud_depth(device),
            inputs_layout,
        }
    }
}
