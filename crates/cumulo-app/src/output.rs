//! Writing what the user asked for: every file goes to a temporary file in the same folder
//! and is renamed into place only when complete, so a failure never leaves a partial file or
//! damages the previous one.

use std::fs::{self, File};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use image::codecs::gif::{GifEncoder, Repeat};
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, Frame, ImageEncoder, RgbaImage};

/// Writes `path` through `write`, atomically.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
) -> Result<()> {
    let folder = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .with_context(|| format!("output path {} names no file", path.display()))?;
    let temporary = folder.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let file = File::create(&temporary)
            .with_context(|| format!("cannot create a file in {}", folder.display()))?;
        let mut writer = BufWriter::new(file);
        write(&mut writer)?;
        let file = writer.into_inner().context("flushing the output")?;
        file.sync_all().context("syncing the output")?;
        fs::rename(&temporary, path)
            .with_context(|| format!("cannot move the output into {}", path.display()))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&temporary);
    }
    result.with_context(|| format!("writing {}", path.display()))
}

/// The image formats `cumulo render` writes, by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit RGBA PNG.
    Png,
    /// 32-bit float RGBA OpenEXR: the linear image.
    Exr,
}

impl ImageFormat {
    /// The format of `path`, from its extension.
    pub fn of(path: &Path) -> Result<Self> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("png") => Ok(Self::Png),
            Some("exr") => Ok(Self::Exr),
            other => bail!(
                "cannot write {}: the extension {} is not supported; use .png or .exr",
                path.display(),
                other.map_or("(none)".to_string(), |e| format!(".{e}"))
            ),
        }
    }
}

/// Writes RGBA8 pixels as a PNG.
pub fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<()> {
    write_atomically(path, |writer| {
        PngEncoder::new(writer)
            .write_image(rgba, width, height, ExtendedColorType::Rgba8)
            .context("encoding the PNG")
    })
}

/// Writes RGBA float pixels as an OpenEXR file.
pub fn write_exr(path: &Path, width: u32, height: u32, rgba: Vec<f32>) -> Result<()> {
    let image = image::Rgba32FImage::from_raw(width, height, rgba)
        .context("the rendered image has the wrong size")?;
    write_atomically(path, |writer| {
        image
            .write_to(writer, image::ImageFormat::OpenExr)
            .context("encoding the EXR")
    })
}

/// Writes RGBA8 frames as a looping GIF, `fps` frames per second. Frames are encoded as the
/// iterator makes them, so a long animation is never held in memory whole; any frame's error
/// stops the write and leaves no file.
pub fn write_gif(
    path: &Path,
    width: u32,
    height: u32,
    frames: impl Iterator<Item = Result<Vec<u8>>>,
    fps: u32,
) -> Result<()> {
    write_atomically(path, |writer| {
        let mut encoder = GifEncoder::new_with_speed(writer, 10);
        encoder.set_repeat(Repeat::Infinite)?;
        let delay = image::Delay::from_numer_denom_ms(1000, fps);
        for pixels in frames {
            let image = RgbaImage::from_raw(width, height, pixels?)
                .context("a rendered frame has the wrong size")?;
            encoder.encode_frame(Frame::from_parts(image, 0, 0, delay))?;
        }
        Ok(())
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A write that fails half way (a full disk, a crash of the encoder) leaves the previous
    /// file as it was and no temporary file behind.
    #[test]
    fn a_failed_write_keeps_the_previous_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("clouds.png");
        std::fs::write(&path, b"the previous image").expect("write");
        let result = write_atomically(&path, |writer| {
            std::io::Write::write_all(writer, b"half an ima").context("writing")?;
            anyhow::bail!("No space left on device (a stand-in)")
        });
        let message = format!("{:#}", result.expect_err("the write fails"));
        assert!(
            message.contains("No space left") && message.contains("clouds.png"),
            "{message}"
        );
        assert_eq!(std::fs::read(&path).expect("read"), b"the previous image");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names.len(), 1, "a temporary file was left: {names:?}");
    }

    /// A complete write replaces the file.
    #[test]
    fn a_complete_write_replaces_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("settings.toml");
        std::fs::write(&path, b"old").expect("write");
        write_atomically(&path, |writer| {
            std::io::Write::write_all(writer, b"new").context("writing")
        })
        .expect("write");
        assert_eq!(std::fs::read(&path).expect("read"), b"new");
    }
}
