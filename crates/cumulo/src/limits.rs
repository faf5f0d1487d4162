//! What the device and the frame's inputs allow: the adapter's capabilities, the settings'
//! resources against the device's limits, the target's size and the frame's time. Each
//! refusal names the setting or input and what is allowed.

use crate::cloud_resources::physical_grid_size;
use crate::error::Error;
use crate::passes::{physical_light, LIGHT_VOLUME_FORMAT};
use crate::scene::Camera;
use crate::settings::Settings;
use crate::view::Target;
use crate::volume::{GridTexture, Volume};

/// Checks that an adapter can run every pass: the voxelization writes storage buffers from
/// fragment shaders and runs compute passes.
pub fn check_adapter(adapter: &wgpu::Adapter) -> Result<(), Error> {
    let downlevel = adapter.get_downlevel_capabilities();
    let needed = [
        (wgpu::DownlevelFlags::COMPUTE_SHADERS, "compute shaders"),
        (
            wgpu::DownlevelFlags::FRAGMENT_WRITABLE_STORAGE,
            "storage buffers written from fragment shaders",
        ),
        (
            wgpu::DownlevelFlags::SHADER_F16_IN_F32,
            "f16 packing in shaders (pack2x16float)",
        ),
    ];
    for (flag, what) in needed {
        if !downlevel.flags.contains(flag) {
            let info = adapter.get_info();
            return Err(Error::Unsupported {
                what: format!(
                    "{what} are not available on {} ({:?}); use a Vulkan, Metal, DX12 or \
                     WebGPU adapter, or Mesa's lavapipe (mesa-vulkan-drivers)",
                    info.name, info.backend
                ),
            });
        }
    }
    Ok(())
}

/// Refuses what a frame is handed that no picture can come from: an empty target, a time that
/// is not a finite number of seconds, a camera with a non-finite or degenerate pose or
/// projection.
pub(crate) fn check_frame_inputs(
    target: &Target<'_>,
    camera: &Camera,
    time: f32,
) -> Result<(), Error> {
    check_target_and_time(target, time)?;
    camera.check()
}

/// Refuses an empty target and a time that is not a finite number of seconds.
pub(crate) fn check_target_and_time(target: &Target<'_>, time: f32) -> Result<(), Error> {
    if target.width == 0 || target.height == 0 {
        return Err(Error::EmptyTarget {
            width: target.width,
            height: target.height,
        });
    }
    if !time.is_finite() {
        return Err(Error::NonFiniteTime { time });
    }
    Ok(())
}

/// Refuses settings whose resources the device cannot hold, naming the limit.
pub fn check_limits(device: &wgpu::Device, settings: &Settings) -> Result<(), Error> {
    let limits = device.limits();
    let resolution = settings.volume.resolution;
    let exceeds = |what, requested: u64, limit_name, limit: u64| {
        if requested > limit {
            Err(Error::LimitExceeded {
                what,
                requested,
                limit_name,
                limit,
            })
        } else {
            Ok(())
        }
    };
    exceeds(
        "volume resolution",
        resolution.into(),
        "max_texture_dimension_3d",
        limits.max_texture_dimension_3d.into(),
    )?;
    exceeds(
        "noise resolution",
        settings.noise.resolution.into(),
        "max_texture_dimension_3d",
        limits.max_texture_dimension_3d.into(),
    )?;
    exceeds(
        "shadow map resolution",
        settings.shadows.resolution.into(),
        "max_texture_dimension_2d",
        limits.max_texture_dimension_2d.into(),
    )?;
    if settings.field.enabled && settings.shadows.enabled {
        exceeds(
            "the sky's shadow map resolution (field.shadow_resolution)",
            settings.field.shadow_resolution.into(),
            "max_texture_dimension_2d",
            limits.max_texture_dimension_2d.into(),
        )?;
    }
    exceeds(
        "light map resolution",
        settings.volume.light_map_resolution.into(),
        "max_texture_dimension_2d",
        limits.max_texture_dimension_2d.into(),
    )?;
    let volume_bytes = Volume::buffer_size(resolution, settings.volume.mip_levels);
    exceeds(
        "volume level buffer (bytes)",
        volume_bytes,
        "max_storage_buffer_binding_size",
        limits.max_storage_buffer_binding_size,
    )?;
    exceeds(
        "volume level buffer (bytes)",
        volume_bytes,
        "max_buffer_size",
        limits.max_buffer_size,
    )?;
    let light_volume_bytes = GridTexture::buffer_size(resolution, LIGHT_VOLUME_FORMAT);
    exceeds(
        "light volume buffer (bytes)",
        light_volume_bytes,
        "max_storage_buffer_binding_size",
        limits.max_storage_buffer_binding_size,
    )?;
    if let Some(resolution) = physical_grid_size(settings) {
        exceeds(
            "physical lighting grid (bytes)",
            2 * GridTexture::buffer_size(resolution, physical_light::LIGHTING_FORMAT),
            "max_storage_buffer_binding_size",
            limits.max_storage_buffer_binding_size,
        )?;
    }
    let billboards = (settings.billboards.count as usize + settings.billboards.extra.len()) as u64;
    exceeds(
        "billboard buffer (bytes)",
        billboards.next_power_of_two() * 16,
        "max_buffer_size",
        limits.max_buffer_size,
    )
}

/// Refuses a target size the device cannot render.
pub fn check_target_size(device: &wgpu::Device, width: u32, height: u32) -> Result<(), Error> {
    if width == 0 || height == 0 {
        return Err(Error::EmptyTarget { width, height });
    }
    let limit = device.limits().max_texture_dimension_2d;
    let largest = width.max(height);
    if largest > limit {
        return Err(Error::LimitExceeded {
            what: "render target side",
            requested: largest.into(),
            limit_name: "max_texture_dimension_2d",
            limit: limit.into(),
        });
    }
    Ok(())
}
