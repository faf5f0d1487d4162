//! Faults a user or a driver can cause: limits smaller than the settings need, and a device
//! that is lost. Each is refused or reported, never a panic.

mod common;

use common::gpu;
use cumulo::{Camera, Renderer, Settings};

/// More billboards than the device's buffers may hold are refused at creation, naming the
/// limit (here a device limited to 1 MiB buffers; 100000 billboards need 2 MiB).
#[test]
fn too_many_billboards_for_the_buffer_limit_are_refused() {
    let gpu = gpu();
    let limits = wgpu::Limits {
        max_buffer_size: 1 << 20,
        max_storage_buffer_binding_size: 1 << 20,
        ..gpu.adapter.limits()
    };
    let (device, queue) = pollster::block_on(gpu.adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: limits,
        ..Default::default()
    }))
    .expect("device");
    let mut settings = Settings::default();
    settings.billboards.count = 100_000;
    let refused = Renderer::new(&device, &queue, wgpu::TextureFormat::Rgba8Unorm, &settings);
    match refused {
        Err(cumulo::Error::LimitExceeded { limit_name, .. }) => {
            assert_eq!(limit_name, "max_buffer_size")
        }
        Err(other) => panic!("wrong error: {other}"),
        Ok(_) => panic!("100000 billboards accepted on a 1 MiB buffer limit"),
    }
    // A 128³ volume's level buffer (9.4 MiB) is refused the same way.
    settings.billboards.count = 200;
    settings.volume.resolution = 128;
    let volume = Renderer::new(&device, &queue, wgpu::TextureFormat::Rgba8Unorm, &settings);
    assert!(
        matches!(&volume, Err(cumulo::Error::LimitExceeded { limit_name, .. }) if limit_name.starts_with("max_")),
        "{:?}",
        volume.err()
    );
    settings.volume.resolution = 32;
    assert!(Renderer::new(&device, &queue, wgpu::TextureFormat::Rgba8Unorm, &settings).is_ok());
}

/// A shadow map larger than the device's 2D textures is refused, naming it (a device limited
/// to 1024² textures; 2048 texels asked for); the renderer keeps its settings.
#[test]
fn a_shadow_map_beyond_the_texture_limit_is_refused() {
    let gpu = gpu();
    let limits = wgpu::Limits {
        max_texture_dimension_2d: 1024,
        ..gpu.adapter.limits()
    };
    let (device, queue) = pollster::block_on(gpu.adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: limits,
        ..Default::default()
    }))
    .expect("device");
    let mut settings = Settings::default();
    settings.volume.light_map_resolution = 512;
    let mut renderer = Renderer::new(&device, &queue, wgpu::TextureFormat::Rgba8Unorm, &settings)
        .expect("renderer");
    let mut big = settings.clone();
    big.shadows.resolution = 2048;
    for refused in [
        Renderer::new(&device, &queue, wgpu::TextureFormat::Rgba8Unorm, &big).err(),
        renderer.set_settings(&device, &queue, &big).err(),
    ] {
        match refused {
            Some(cumulo::Error::LimitExceeded {
                what, limit_name, ..
            }) => {
                assert_eq!(what, "shadow map resolution");
                assert_eq!(limit_name, "max_texture_dimension_2d");
            }
            other => panic!("a 2048² shadow map on a 1024² limit: {other:?}"),
        }
    }
    assert_eq!(renderer.settings(), &settings);
}

/// After the device is lost (destroyed here), recording a frame does not panic; the failure
/// reaches the device's error handler, where the CLI reports it and exits.
#[test]
fn a_lost_device_does_not_panic() {
    let gpu = gpu();
    let settings = Settings::default();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let target =
        cumulo::headless::OffscreenTarget::new(&gpu.device, 16, 16, format).expect("target");
    gpu.device.destroy();
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    let result = renderer.render(
        &gpu.device,
        &gpu.queue,
        &mut encoder,
        &target.target(),
        &Camera::from(&settings.camera),
        0.0,
    );
    assert!(result.is_ok(), "recording itself does not fail: {result:?}");
    gpu.queue.submit([encoder.finish()]);
    let pixels = gpu.read_texture(&target.texture, 0);
    assert!(pixels.is_empty(), "a lost device reads nothing back");
}
