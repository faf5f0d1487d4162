//! The cloud's 3D texture (SPEC.md §0, §1): a `dim³` volume and its mip chain (4 levels by
//! default, as the reference had: `volume.mip_levels`).
//!
//! The passes write it through a storage buffer that holds every level, rows padded to 256
//! bytes, and each frame copies the levels into a sampled `rgba8unorm` 3D texture (red = lit,
//! green = inside). Writing a buffer rather than a 3D storage texture is what makes the same
//! path work on wgpu's GL backend, where a 3D storage binding reaches only slice 0 (SPEC.md,
//! "Portability facts"), and on WebGPU, where `r8unorm` is no storage format.

/// The format of the volume's 3D texture: red = lit, green = inside (fractions in the mips).
pub const VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Texels per row of one level of the volume in the level buffer: rows are padded to 256 bytes
/// so every level can be copied into the 3D texture (wgpu's `COPY_BYTES_PER_ROW_ALIGNMENT`).
pub fn padded_row_texels(level_dim: u32) -> u32 {
    let bytes = level_dim * 4;
    bytes.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT / 4
}

/// Where one mip level lives in the level buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LevelLayout {
    /// Offset of the level's first texel, in 4-byte words.
    pub offset_words: u32,
    /// Texels per axis.
    pub dim: u32,
    /// Texels per padded row.
    pub row_stride: u32,
}

impl LevelLayout {
    /// Words the level takes in the buffer.
    pub fn words(&self) -> u32 {
        self.row_stride * self.dim * self.dim
    }

    /// Word of texel (x, y, z) of this level.
    pub fn word(&self, x: u32, y: u32, z: u32) -> usize {
        (self.offset_words + (z * self.dim + y) * self.row_stride + x) as usize
    }
}

/// The layout of the first `levels` levels of a `resolution³` volume, level 0 first; the chain
/// stops early at 1³.
pub fn level_layouts(resolution: u32, levels: u32) -> Vec<LevelLayout> {
    let mut layouts = Vec::new();
    let mut offset_words = 0;
    let mut dim = resolution;
    while dim >= 1 && layouts.len() < levels.max(1) as usize {
        let layout = LevelLayout {
            offset_words,
            dim,
            row_stride: padded_row_texels(dim),
        };
        offset_words += layout.words();
        layouts.push(layout);
        dim /= 2;
    }
    layouts
}

/// The volume's GPU resources.
pub struct Volume {
    /// Voxels per axis of level 0.
    pub resolution: u32,
    /// Every level's place in `levels`.
    pub layouts: Vec<LevelLayout>,
    /// All levels, packed rgba8unorm texels in padded rows.
    pub levels: wgpu::Buffer,
    /// The sampled texture with every level of the chain.
    pub texture: wgpu::Texture,
    /// A view of all mip levels.
    pub view: wgpu::TextureView,
}

impl Volume {
    /// Bytes of the level buffer of a `resolution³` volume of `levels` levels.
    pub fn buffer_size(resolution: u32, levels: u32) -> u64 {
        level_layouts(resolution, levels)
            .iter()
            .map(|l| u64::from(l.words()) * 4)
            .sum()
    }

    /// Creates the buffer and texture of a `resolution³` volume of `levels` levels.
    pub fn new(device: &wgpu::Device, resolution: u32, levels: u32) -> Self {
        let layouts = level_layouts(resolution, levels);
        let levels = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("Volume::levels"),
            size: Self::buffer_size(resolution, levels),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("Volume::texture"),
            size: wgpu::Extent3d {
                width: resolution,
                height: resolution,
                depth_or_array_layers: resolution,
            },
            mip_level_count: layouts.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: VOLUME_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("Volume::view"),
            ..Default::default()
        });
        Self {
            resolution,
            layouts,
            levels,
            texture,
            view,
        }
    }

    /// Clears level 0 (the passes rebuild the rest from it).
    pub fn clear(&self, encoder: &mut wgpu::CommandEncoder) {
        let level0_bytes = u64::from(self.layouts[0].words()) * 4;
        encoder.clear_buffer(&self.levels, 0, Some(level0_bytes));
    }

    /// Copies every level of the buffer into the sampled texture.
    pub fn copy_levels_to_texture(&self, encoder: &mut wgpu::CommandEncoder) {
        for (mip, layout) in self.layouts.iter().enumerate() {
            encoder.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.levels,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: u64::from(layout.offset_words) * 4,
                        bytes_per_row: Some(layout.row_stride * 4),
                        rows_per_image: Some(layout.dim),
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: mip as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width: layout.dim,
                    height: layout.dim,
                    depth_or_array_layers: layout.dim,
                },
            );
        }
    }
}

/// A `dim² x depth` single-level 3D texture that a compute pass fills through a storage buffer every
/// frame (the light and fog volumes): rows padded to 256 bytes, copied into the texture after
/// the pass, because a 3D storage texture reaches only slice 0 on wgpu's GL backend.
pub struct GridTexture {
    /// Texels along x and y.
    pub resolution: u32,
    /// Texels along z (`resolution`, or a multiple where several grids are stacked).
    pub depth: u32,
    bytes_per_row: u32,
    /// What the compute pass writes.
    pub buffer: wgpu::Buffer,
    /// The sampled texture.
    pub texture: wgpu::Texture,
    /// Its view.
    pub view: wgpu::TextureView,
}

impl GridTexture {
    /// Bytes of one padded row of `resolution` texels of `format`.
    pub fn bytes_per_row(resolution: u32, format: wgpu::TextureFormat) -> u32 {
        let texel = format.block_copy_size(None).unwrap_or(4);
        (resolution * texel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
    }

    /// Bytes of the buffer of a `resolution³` grid of `format`.
    pub fn buffer_size(resolution: u32, format: wgpu::TextureFormat) -> u64 {
        u64::from(Self::bytes_per_row(resolution, format)) * u64::from(resolution).pow(2)
    }

    /// Creates the buffer and texture of a `resolution³` grid of `format`.
    pub fn new(
        device: &wgpu::Device,
        label: &str,
        resolution: u32,
        format: wgpu::TextureFormat,
    ) -> Self {
        Self::stacked(device, label, resolution, 1, format)
    }

    /// Creates the buffer and texture of `stack` `resolution³` grids of `format`, one above the
    /// other along z.
    pub fn stacked(
        device: &wgpu::Device,
        label: &str,
        resolution: u32,
        stack: u32,
        format: wgpu::TextureFormat,
    ) -> Self {
        let depth = resolution * stack;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: Self::buffer_size(resolution, format) * u64::from(stack),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: resolution,
                height: resolution,
                depth_or_array_layers: depth,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        Self {
            resolution,
            depth,
            bytes_per_row: Self::bytes_per_row(resolution, format),
            buffer,
            texture,
            view,
        }
    }

    /// Copies the buffer into the texture.
    pub fn copy_to_texture(&self, encoder: &mut wgpu::CommandEncoder) {
        let dim = self.resolution;
        encoder.copy_buffer_to_texture(
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.bytes_per_row),
                    rows_per_image: Some(dim),
                },
            },
            self.texture.as_image_copy(),
            wgpu::Extent3d {
                width: dim,
                height: dim,
                depth_or_array_layers: self.depth,
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_halve_down_to_one_with_aligned_rows() {
        let dims =
            |levels| -> Vec<u32> { level_layouts(32, levels).iter().map(|l| l.dim).collect() };
        assert_eq!(dims(4), [32, 16, 8, 4]);
        assert_eq!(dims(1), [32]);
        assert_eq!(dims(6), [32, 16, 8, 4, 2, 1]);
        assert_eq!(dims(9), [32, 16, 8, 4, 2, 1]);
        let layouts = level_layouts(32, 6);
        for layout in &layouts {
            assert_eq!((layout.row_stride * 4) % 256, 0);
            assert!(layout.row_stride >= layout.dim);
        }
        assert_eq!(layouts[1].offset_words, layouts[0].words());
    }
}
