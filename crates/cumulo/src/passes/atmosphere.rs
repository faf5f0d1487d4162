//! The atmosphere's tables (`atmosphere.rs`; Hillaire 2020): compute passes that fill the
//! transmittance table (256x64), the multiple scattering table (64x32, with its share from the
//! lit ground apart), the sky-view table (192x108) and the clouds' ambient (physical lighting's
//! two sky colours at the clouds' altitude), each rebuilt only when what it depends on changes;
//! the group the passes that draw the sky read them through (`atmosphere_sky.wgsl`, group 2);
//! and the copy of the ambient into the clouds' uniforms.

use super::cloud_shadow::SHADOW_MAP_FORMAT;
use super::{
    compose, pipeline_layout, sampler_binding, sampler_entry, shader_module, storage_buffer_entry,
    storage_texture_entry, texture_binding, texture_entry, uniform_entry, FILTERABLE, UNFILTERABLE,
};
use crate::atmosphere::{AtmosphereSettings, AtmosphereUniforms};
use crate::uniforms::FrameUniforms;
use glam::Mat4;

/// The medium and the tables' coordinates, after the aerial perspective's lookup (the hosts'
/// `aerial.wgsl`, whose slices the volume's pass and the clouds share).
const ATMOSPHERE_WGSL: &str = concat!(
    include_str!("../aerial.wgsl"),
    include_str!("atmosphere.wgsl")
);
const LOOKUP_WGSL: &str = include_str!("atmosphere_lookup.wgsl");
const SCATTERING_WGSL: &str = include_str!("atmosphere_scattering.wgsl");
/// The sky per pixel from the tables, for a pass that binds [`AtmosphereTables::sky_group`] as
/// its group 2.
pub(crate) const ATMOSPHERE_SKY_WGSL: &str = concat!(
    include_str!("../aerial.wgsl"),
    include_str!("atmosphere.wgsl"),
    include_str!("atmosphere_lookup.wgsl"),
    include_str!("atmosphere_sky.wgsl"),
);

/// The tables' format: filterable, writable by a compute pass on every backend.
pub const TABLE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Texels of the transmittance table, of the multiple scattering table and of the sky-view
/// table (`atmosphere.wgsl`'s sizes).
pub const TRANSMITTANCE_SIZE: (u32, u32) = (256, 64);
/// See [`TRANSMITTANCE_SIZE`].
pub const MULTIPLE_SIZE: (u32, u32) = (64, 32);
/// See [`TRANSMITTANCE_SIZE`].
pub const SKY_VIEW_SIZE: (u32, u32) = (192, 108);
/// Slices of the aerial perspective volume (aerial.wgsl's `CUMULO_AERIAL_SIZE`; its columns
/// and rows too without the light shafts, [`aerial_columns`]), and the distance its last slice
/// ends at, km (`CUMULO_AERIAL_DISTANCE_KM`): slice k of
/// 32 ends at `AERIAL_DISTANCE_KM ((k + 1) / 32)²`.
pub const AERIAL_SIZE: u32 = 32;
/// See [`AERIAL_SIZE`].
pub const AERIAL_DISTANCE_KM: f32 = 128.0;
/// The share of the shadow map's width over which, toward its edge, the light shafts fade to
/// no shadow (so that they do not end on a line where the map does).
pub const SHAFT_EDGE: f32 = 0.05;

pub(crate) fn transmittance_source() -> String {
    compose(&[
        ATMOSPHERE_WGSL,
        include_str!("atmosphere_transmittance.wgsl"),
    ])
}

pub(crate) fn multiple_source() -> String {
    compose(&[
        ATMOSPHERE_WGSL,
        LOOKUP_WGSL,
        include_str!("atmosphere_multiple.wgsl"),
    ])
}

pub(crate) fn sky_view_source() -> String {
    compose(&[
        ATMOSPHERE_WGSL,
        LOOKUP_WGSL,
        SCATTERING_WGSL,
        include_str!("atmosphere_sky_view.wgsl"),
    ])
}

pub(crate) fn aerial_source() -> String {
    compose(&[
        super::COMMON_WGSL,
        crate::shadow::WGSL,
        ATMOSPHERE_WGSL,
        LOOKUP_WGSL,
        SCATTERING_WGSL,
        include_str!("atmosphere_aerial.wgsl"),
    ])
}

pub(crate) fn ambient_source() -> String {
    compose(&[
        ATMOSPHERE_WGSL,
        LOOKUP_WGSL,
        SCATTERING_WGSL,
        include_str!("atmosphere_ambient.wgsl"),
    ])
}

/// One table's compute pipeline and its group-0 layout.
struct TablePass {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl TablePass {
    /// A pass of `entries` running `entry` of `source`.
    fn new(
        device: &wgpu::Device,
        label: &str,
        entries: &[wgpu::BindGroupLayoutEntry],
        source: String,
        entry: &str,
    ) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&format!("{label}::layout")),
            entries,
        });
        let pipeline_layout = pipeline_layout(device, label, &[&layout]);
        let module = shader_module(device, &format!("{label}::shader"), source);
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { pipeline, layout }
    }
}

/// The atmosphere's pipelines (shared), the layout of the group the sky's passes read, and
/// the tables' sampler.
pub struct AtmospherePasses {
    transmittance: TablePass,
    multiple: TablePass,
    sky_view: TablePass,
    ambient: TablePass,
    /// The aerial perspective volume's pass: the view's frame (group 0), its tables (1) and
    /// the clouds' shadow map its light shafts read (2).
    aerial: wgpu::ComputePipeline,
    aerial_layout: wgpu::BindGroupLayout,
    shafts_layout: wgpu::BindGroupLayout,
    /// A shadow map of one texel and no cloud, for a frame without one.
    no_shadow: wgpu::TextureView,
    /// Group 2 of the passes that draw the sky (`atmosphere_sky.wgsl`).
    pub(crate) sky_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl AtmospherePasses {
    /// Builds the three tables' pipelines.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let compute = wgpu::ShaderStages::COMPUTE;
        let d2 = wgpu::TextureViewDimension::D2;
        let out = |binding| storage_texture_entry(binding, compute, TABLE_FORMAT);
        // What the passes after the transmittance read: the values (0), the transmittance table
        // (1) and its sampler (2), the multiple scattering table (3) and its ground share (5).
        let reads = [
            uniform_entry(0, compute),
            texture_entry(1, compute, d2, FILTERABLE),
            sampler_entry(2, compute),
            texture_entry(3, compute, d2, FILTERABLE),
        ];
        let ground_table = texture_entry(5, compute, d2, FILTERABLE);
        let transmittance = TablePass::new(
            device,
            "Atmosphere::transmittance",
            &[uniform_entry(0, compute), out(1)],
            transmittance_source(),
            "build_transmittance",
        );
        let multiple = TablePass::new(
            device,
            "Atmosphere::multiple",
            &[reads[0], reads[1], reads[2], out(3), out(4)],
            multiple_source(),
            "build_multiple",
        );
        let sky_view = TablePass::new(
            device,
            "Atmosphere::sky_view",
            &[reads.as_slice(), &[out(4), ground_table]].concat(),
            sky_view_source(),
            "build_sky_view",
        );
        let ambient = TablePass::new(
            device,
            "Atmosphere::ambient",
            &[
                reads.as_slice(),
                &[ground_table, storage_buffer_entry(6, compute)],
            ]
            .concat(),
            ambient_source(),
            "build_ambient",
        );
        let aerial_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Atmosphere::aerial_layout"),
            entries: &[
                reads[0],
                reads[1],
                reads[2],
                reads[3],
                ground_table,
                storage_buffer_entry(6, compute),
                out(7),
            ],
        });
        let shafts_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Atmosphere::shafts_layout"),
            entries: &[
                texture_entry(0, compute, d2, UNFILTERABLE),
                uniform_entry(1, compute),
            ],
        });
        let no_shadow = crate::gpu::texture_2d(
            device,
            "Atmosphere::no_shadow",
            (1, 1),
            SHADOW_MAP_FORMAT,
            wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&Default::default());
        let aerial_pipeline_layout = pipeline_layout(
            device,
            "Atmosphere::aerial",
            &[frame_layout, &aerial_layout, &shafts_layout],
        );
        let aerial_module = shader_module(device, "Atmosphere::aerial::shader", aerial_source());
        let aerial = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("Atmosphere::aerial"),
            layout: Some(&aerial_pipeline_layout),
            module: &aerial_module,
            entry_point: Some("build_aerial"),
            compilation_options: Default::default(),
            cache: None,
        });
        let stages = wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE;
        let sky_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Atmosphere::sky_layout"),
            entries: &[
                uniform_entry(0, stages),
                texture_entry(1, stages, d2, FILTERABLE),
                texture_entry(2, stages, d2, FILTERABLE),
                sampler_entry(3, stages),
                texture_entry(4, stages, wgpu::TextureViewDimension::D3, FILTERABLE),
                texture_entry(5, stages, d2, FILTERABLE),
            ],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("Atmosphere::sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            transmittance,
            multiple,
            sky_view,
            ambient,
            aerial,
            aerial_layout,
            shafts_layout,
            no_shadow,
            sky_layout,
            sampler,
        }
    }
}

/// Which of a view's atmosphere tables a frame rebuilds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TablesDue {
    /// The air changed: every table.
    pub air: bool,
    /// The eye's altitude or the sun: the sky-view table.
    pub view: bool,
    /// The clouds' altitude or the sun: their ambient.
    pub ambient: bool,
}

impl TablesDue {
    /// Whether any table is due.
    pub fn any(&self) -> bool {
        self.air || self.view || self.ambient
    }
}

/// A table's texture and its view.
struct Table {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

impl Table {
    fn new(device: &wgpu::Device, label: &str, size: (u32, u32)) -> Self {
        let usage = wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC;
        let texture = crate::gpu::texture_2d(device, label, size, TABLE_FORMAT, usage);
        let view = texture.create_view(&Default::default());
        Self { texture, view }
    }
}

/// The aerial perspective volume at a view's size (`columns` by 32 slices), the light
/// shafts' image beside it (what the clouds' shadows take from each whole column), and the
/// group its pass writes them through.
struct AerialVolume {
    columns: (u32, u32),
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    /// What the pass writes, copied into `texture` after it (`atmosphere_aerial.wgsl`: wgpu's
    /// GL backend writes only the first slice of a 3D storage texture).
    written: wgpu::Buffer,
    shafts: Table,
    group: wgpu::BindGroup,
}

/// Texels a row of the volume's buffer holds (`atmosphere_aerial.wgsl`'s
/// `aerial_row_texels`): the columns rounded up to 256 bytes.
fn row_texels(columns: u32) -> u32 {
    columns.div_ceil(32) * 32
}

/// What the aerial perspective's pass and the sky's passes read of a view's tables.
#[derive(Clone, Copy)]
struct ReadTables<'a> {
    uniforms: &'a wgpu::Buffer,
    transmittance: &'a Table,
    multiple: &'a Table,
    multiple_ground: &'a Table,
    sky_view: &'a Table,
}

impl<'a> ReadTables<'a> {
    /// What the passes that scatter light read (the sky view, the ambient, the aerial
    /// perspective): the values, the transmittance table and its sampler, the multiple
    /// scattering table and its ground share (bindings 0 to 3 and 5).
    fn scattering(&self, sampler: &'a wgpu::Sampler) -> Vec<wgpu::BindGroupEntry<'a>> {
        vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: self.uniforms.as_entire_binding(),
            },
            texture_binding(1, &self.transmittance.view),
            sampler_binding(2, sampler),
            texture_binding(3, &self.multiple.view),
            texture_binding(5, &self.multiple_ground.view),
        ]
    }
}

/// The light shafts' values (`atmosphere_aerial.wgsl`'s `Shafts`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ShaftUniforms {
    map_from_world: [[f32; 4]; 4],
    /// 1 where the shadow map is read; [`SHAFT_EDGE`]; unused.
    flags: [f32; 4],
}

impl AerialVolume {
    /// The volume `columns` wide and high over `tables`, and the group of the sky's passes
    /// that reads them.
    fn new(
        device: &wgpu::Device,
        passes: &AtmospherePasses,
        tables: ReadTables<'_>,
        columns: (u32, u32),
    ) -> (Self, wgpu::BindGroup) {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("Atmosphere::aerial"),
            size: wgpu::Extent3d {
                width: columns.0,
                height: columns.1,
                depth_or_array_layers: AERIAL_SIZE,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: TABLE_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let written = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("Atmosphere::aerial_written"),
            size: 8 * u64::from(row_texels(columns.0) * columns.1 * AERIAL_SIZE),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let shafts = Table::new(device, "Atmosphere::shafts", columns);
        let values = wgpu::BindGroupEntry {
            binding: 0,
            resource: tables.uniforms.as_entire_binding(),
        };
        let sampler = &passes.sampler;
        let writes = group(
            device,
            "Atmosphere::build_aerial",
            &passes.aerial_layout,
            &[
                tables.scattering(sampler),
                vec![
                    wgpu::BindGroupEntry {
                        binding: 6,
                        resource: written.as_entire_binding(),
                    },
                    texture_binding(7, &shafts.view),
                ],
            ]
            .concat(),
        );
        let sky_group = group(
            device,
            "Atmosphere::sky_group",
            &passes.sky_layout,
            &[
                values,
                texture_binding(1, &tables.transmittance.view),
                texture_binding(2, &tables.sky_view.view),
                sampler_binding(3, sampler),
                texture_binding(4, &view),
                texture_binding(5, &shafts.view),
            ],
        );
        let volume = Self {
            columns,
            texture,
            view,
            written,
            shafts,
            group: writes,
        };
        (volume, sky_group)
    }
}

fn group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    entries: &[wgpu::BindGroupEntry<'_>],
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries,
    })
}

/// The aerial perspective volume's columns for a target of `size` pixels: 32x32, or with the
/// light shafts one for every `shaft_pixels` pixels each way (at least 32, at most `limit`,
/// the device's 3D texture limit).
pub fn aerial_columns(
    air: &AtmosphereSettings,
    (width, height): (u32, u32),
    limit: u32,
) -> (u32, u32) {
    if !air.light_shafts {
        return (AERIAL_SIZE, AERIAL_SIZE);
    }
    let columns = |pixels: u32| {
        pixels
            .div_ceil(air.shaft_pixels)
            .clamp(AERIAL_SIZE, limit.max(AERIAL_SIZE))
    };
    (columns(width), columns(height))
}

/// A view's atmosphere: its values, its three tables, its aerial perspective volume and the
/// bind groups that build and read them. The sky-view table depends on the eye's altitude, so
/// each view has its own.
pub struct AtmosphereTables {
    uniforms: wgpu::Buffer,
    transmittance: Table,
    multiple: Table,
    /// The multiple scattering table's share from the lit ground, apart.
    multiple_ground: Table,
    sky_view: Table,
    /// The clouds' ambient: physical lighting's `sky_top` and `sky_bottom` (two `vec4f`).
    ambient: wgpu::Buffer,
    aerial: AerialVolume,
    /// The light shafts' values: the shadow map's `map_from_world`, whether it is read.
    shafts_uniforms: wgpu::Buffer,
    builds: [wgpu::BindGroup; 4],
    /// Group 2 of the passes that draw the sky.
    pub(crate) sky_group: wgpu::BindGroup,
    /// The values the tables were last built for.
    built: Option<AtmosphereUniforms>,
}

impl AtmosphereTables {
    /// The tables of a view, not yet built.
    pub fn new(device: &wgpu::Device, passes: &AtmospherePasses) -> Self {
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("Atmosphere::uniforms"),
            size: std::mem::size_of::<AtmosphereUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let transmittance = Table::new(device, "Atmosphere::transmittance", TRANSMITTANCE_SIZE);
        let multiple = Table::new(device, "Atmosphere::multiple", MULTIPLE_SIZE);
        let multiple_ground = Table::new(device, "Atmosphere::multiple_ground", MULTIPLE_SIZE);
        let sky_view = Table::new(device, "Atmosphere::sky_view", SKY_VIEW_SIZE);
        let ambient = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("Atmosphere::ambient"),
            size: 32,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let shafts_uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("Atmosphere::shafts"),
            size: std::mem::size_of::<ShaftUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let values = wgpu::BindGroupEntry {
            binding: 0,
            resource: uniforms.as_entire_binding(),
        };
        let sampler = &passes.sampler;
        let read = ReadTables {
            uniforms: &uniforms,
            transmittance: &transmittance,
            multiple: &multiple,
            multiple_ground: &multiple_ground,
            sky_view: &sky_view,
        };
        // What the sky view and the ambient both read.
        let scattering = read.scattering(sampler);
        let ambient_entry = wgpu::BindGroupEntry {
            binding: 6,
            resource: ambient.as_entire_binding(),
        };
        let builds = [
            group(
                device,
                "Atmosphere::build_transmittance",
                &passes.transmittance.layout,
                &[values.clone(), texture_binding(1, &transmittance.view)],
            ),
            group(
                device,
                "Atmosphere::build_multiple",
                &passes.multiple.layout,
                &[
                    values.clone(),
                    texture_binding(1, &transmittance.view),
                    sampler_binding(2, sampler),
                    texture_binding(3, &multiple.view),
                    texture_binding(4, &multiple_ground.view),
                ],
            ),
            group(
                device,
                "Atmosphere::build_sky_view",
                &passes.sky_view.layout,
                &[scattering.clone(), vec![texture_binding(4, &sky_view.view)]].concat(),
            ),
            group(
                device,
                "Atmosphere::build_ambient",
                &passes.ambient.layout,
                &[scattering, vec![ambient_entry]].concat(),
            ),
        ];
        let (aerial, sky_group) =
            AerialVolume::new(device, passes, read, (AERIAL_SIZE, AERIAL_SIZE));
        Self {
            uniforms,
            transmittance,
            multiple,
            multiple_ground,
            sky_view,
            ambient,
            aerial,
            shafts_uniforms,
            builds,
            sky_group,
            built: None,
        }
    }

    /// Makes the aerial perspective volume `columns` wide and high (and the light shafts'
    /// image beside it), and the groups that write and read them, where its size changes.
    fn resize_aerial(
        &mut self,
        device: &wgpu::Device,
        passes: &AtmospherePasses,
        columns: (u32, u32),
    ) {
        if self.aerial.columns == columns {
            return;
        }
        let tables = ReadTables {
            uniforms: &self.uniforms,
            transmittance: &self.transmittance,
            multiple: &self.multiple,
            multiple_ground: &self.multiple_ground,
            sky_view: &self.sky_view,
        };
        (self.aerial, self.sky_group) = AerialVolume::new(device, passes, tables, columns);
    }

    /// Writes this frame's values and says which tables they change: the air changed, all of
    /// them; the eye's altitude or the sun, the sky's view; the clouds' altitude or the sun,
    /// their ambient. Where the atmosphere is not drawn, none (the sky's passes read that it is
    /// off).
    pub fn update(&mut self, queue: &wgpu::Queue, values: AtmosphereUniforms) -> TablesDue {
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&values));
        if values.eye[1] == 0.0 {
            return TablesDue::default();
        }
        let same = self.built.map(|built| built.same_tables(&values));
        let (air, view, ambient) = same.unwrap_or_default();
        self.built = Some(values);
        TablesDue {
            air: !air,
            view: !view,
            ambient: !ambient,
        }
    }

    /// Records the passes of the tables `due` (from [`AtmosphereTables::update`]), if any.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        passes: &AtmospherePasses,
        due: TablesDue,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) {
        if !due.any() {
            return;
        }
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("Atmosphere::tables"),
            timestamp_writes,
        });
        let run =
            |pass: &mut wgpu::ComputePass<'_>, table: &TablePass, i: usize, size: (u32, u32)| {
                pass.set_pipeline(&table.pipeline);
                pass.set_bind_group(0, &self.builds[i], &[]);
                pass.dispatch_workgroups(size.0.div_ceil(8), size.1.div_ceil(8), 1);
            };
        if due.air {
            run(&mut pass, &passes.transmittance, 0, TRANSMITTANCE_SIZE);
            run(&mut pass, &passes.multiple, 1, MULTIPLE_SIZE);
        }
        if due.air || due.view {
            run(&mut pass, &passes.sky_view, 2, SKY_VIEW_SIZE);
        }
        if due.air || due.ambient {
            // One workgroup of 256 directions.
            run(&mut pass, &passes.ambient, 3, (8, 8));
        }
    }

    /// Records the aerial perspective volume's pass for the view whose frame group (its
    /// uniforms: the camera) is `frame`, every frame the atmosphere is drawn (the camera
    /// moves), `columns` wide and high ([`aerial_columns`]); its light shafts through
    /// `shadow`, the clouds' shadow map and its `map_from_world`, where there is one.
    #[allow(clippy::too_many_arguments)]
    pub fn encode_aerial(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        passes: &AtmospherePasses,
        frame: &wgpu::BindGroup,
        columns: (u32, u32),
        shadow: Option<(&wgpu::TextureView, Mat4)>,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) {
        self.resize_aerial(device, passes, columns);
        let (map, map_from_world, read) = match shadow {
            Some((map, matrix)) => (map, matrix, 1.0f32),
            None => (&passes.no_shadow, Mat4::IDENTITY, 0.0),
        };
        let values = ShaftUniforms {
            map_from_world: map_from_world.to_cols_array_2d(),
            flags: [read, SHAFT_EDGE, 0.0, 0.0],
        };
        queue.write_buffer(&self.shafts_uniforms, 0, bytemuck::bytes_of(&values));
        let shadow_group = group(
            device,
            "Atmosphere::shafts",
            &passes.shafts_layout,
            &[
                texture_binding(0, map),
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.shafts_uniforms.as_entire_binding(),
                },
            ],
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("Atmosphere::aerial"),
            timestamp_writes,
        });
        pass.set_pipeline(&passes.aerial);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, &self.aerial.group, &[]);
        pass.set_bind_group(2, &shadow_group, &[]);
        pass.dispatch_workgroups(columns.0.div_ceil(8), columns.1.div_ceil(8), 1);
        drop(pass);
        let volume = &self.aerial;
        encoder.copy_buffer_to_texture(
            wgpu::TexelCopyBufferInfo {
                buffer: &volume.written,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(8 * row_texels(columns.0)),
                    rows_per_image: Some(columns.1),
                },
            },
            volume.texture.as_image_copy(),
            wgpu::Extent3d {
                width: columns.0,
                height: columns.1,
                depth_or_array_layers: AERIAL_SIZE,
            },
        );
    }

    /// Copies the clouds' ambient into `uniforms` (a [`FrameUniforms`] buffer): its
    /// `physical_sky_top` and `physical_sky_bottom` colours (their `w`s, which hold other
    /// values, kept), after [`AtmosphereTables::encode`] and before the passes that read them.
    pub fn copy_ambient(&self, encoder: &mut wgpu::CommandEncoder, uniforms: &wgpu::Buffer) {
        let top = std::mem::offset_of!(FrameUniforms, physical_sky_top) as u64;
        let bottom = std::mem::offset_of!(FrameUniforms, physical_sky_bottom) as u64;
        encoder.copy_buffer_to_buffer(&self.ambient, 0, uniforms, top, 12);
        encoder.copy_buffer_to_buffer(&self.ambient, 16, uniforms, bottom, 12);
    }

    /// The transmittance table, the multiple scattering table, its share from the lit ground,
    /// the sky-view table, the aerial perspective volume and the light shafts' image, for
    /// checks and debug views.
    pub fn textures(&self) -> [&wgpu::Texture; 6] {
        [
            &self.transmittance.texture,
            &self.multiple.texture,
            &self.multiple_ground.texture,
            &self.sky_view.texture,
            &self.aerial.texture,
            &self.aerial.shafts.texture,
        ]
    }

    /// The aerial perspective volume and its view.
    pub fn aerial(&self) -> (&wgpu::Texture, &wgpu::TextureView) {
        (&self.aerial.texture, &self.aerial.view)
    }

    /// The tables' bytes on the GPU.
    pub fn gpu_bytes(&self) -> u64 {
        let texels = |(w, h): (u32, u32)| u64::from(w * h);
        let columns = texels(self.aerial.columns);
        let written = self.aerial.written.size();
        8 * (texels(TRANSMITTANCE_SIZE) + 2 * texels(MULTIPLE_SIZE) + texels(SKY_VIEW_SIZE))
            + 8 * columns * u64::from(AERIAL_SIZE + 1)
            + written
    }
}
