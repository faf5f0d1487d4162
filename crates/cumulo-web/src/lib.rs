//! cumulo in the browser: the viewer (`cumulo-viewer`, the panels of `cumulo view`) on a
//! WebGPU canvas, drawing with the library's own `Renderer` (docs/WEB.md).
//!
//! The page takes its first options from the URL's query (`?preset=paper-fig9&time=1`,
//! [`PageOptions::from_query`]); where the browser or its device lacks something, it says so
//! on the page instead of leaving a blank canvas. With `report=1` the page posts its first
//! cloud image (read back, RGBA8) to `/result` on the server that served it (the test's
//! check), what became of a settings file to `/settings`, what it saves (settings, screenshots)
//! to `/saved/NAME` instead of downloading it, and with `frames=N` the median time between its
//! first N frames to `/timing`.

//!
//! The parsing and checks are plain Rust and tested natively; the page itself is built for
//! `wasm32-unknown-unknown` only (`cargo run -p xtask -- web`).

use cumulo::field::MAX_VISIBLE_CLOUDS;
use cumulo::settings::{MAX_PHOTONS, MIN_PHOTONS};

#[cfg(target_arch = "wasm32")]
mod page;

/// The presets the page can show, for its menu.
pub fn preset_names() -> Vec<&'static str> {
    cumulo::presets::NAMES.to_vec()
}

/// Settings from the text of a file the page was given (`extends` may name a preset; the
/// page has no other files). An error names what is wrong; the caller keeps its settings.
pub fn settings_from_file_text(text: &str) -> Result<cumulo::Settings, String> {
    cumulo::presets::settings_from_toml(text, "the file", &mut |_| None).map_err(|e| e.to_string())
}

/// What the page draws, from its URL's query.
#[derive(Clone, Debug, PartialEq)]
pub struct PageOptions {
    /// The preset shown first.
    pub preset: String,
    /// The cloud image's size in pixels, whatever the view's (`None`: the view's own).
    pub size: Option<(u32, u32)>,
    /// Start paused at this animation time in seconds; `None`: the clock runs.
    pub time: Option<f32>,
    /// With `report`: take a screenshot of the page (the panels and the cloud) through the
    /// viewer's screenshot path after this many frames.
    pub screenshot_after: Option<u32>,
    /// Post the first frame to `/result`.
    pub report: bool,
    /// With `report`: after this many frames, post the median time between frames to
    /// `/timing` (0: no timing).
    pub timing_frames: u32,
    /// A settings file on the page's server to load after the first frame, as the page's
    /// "Load settings" does with a file the user picks.
    pub settings_file: Option<String>,
    /// Fault injection for the test: destroy the WebGPU device at this frame.
    pub lose_device_after: Option<u32>,
    /// The photons of one estimate (`physical.photons`) in place of the preset's: fewer give
    /// a physical preset's first frame sooner on a slow device, at a noisier light.
    pub photons: Option<u32>,
    /// The most clouds a sky draws (`field.max_visible`) in place of the preset's: fewer give
    /// a sky's frames sooner on a slow device, the farthest and smallest clouds left out.
    pub clouds: Option<u32>,
}

impl Default for PageOptions {
    fn default() -> Self {
        Self {
            preset: "paper-fig9".into(),
            size: None,
            time: None,
            screenshot_after: None,
            report: false,
            timing_frames: 0,
            settings_file: None,
            lose_device_after: None,
            photons: None,
            clouds: None,
        }
    }
}

/// The largest canvas side the page accepts.
pub const MAX_SIDE: u32 = 4096;

impl PageOptions {
    /// Options from a URL query (`?a=b&c=d`, the `?` optional). Unknown keys and bad values are
    /// errors naming the key and what is allowed.
    pub fn from_query(query: &str) -> Result<Self, String> {
        let mut options = Self::default();
        let query = query.strip_prefix('?').unwrap_or(query);
        for pair in query.split('&').filter(|pair| !pair.is_empty()) {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            match key {
                "preset" => {
                    cumulo::presets::preset_text(value).map_err(|e| e.to_string())?;
                    options.preset = value.to_string();
                }
                "size" => {
                    let parsed = value
                        .split_once('x')
                        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)));
                    match parsed {
                        Some((w, h))
                            if (1..=MAX_SIDE).contains(&w) && (1..=MAX_SIDE).contains(&h) =>
                        {
                            options.size = Some((w, h));
                        }
                        _ => {
                            return Err(format!(
                                "size `{value}`: give WIDTHxHEIGHT, each 1 to {MAX_SIDE}"
                            ))
                        }
                    }
                }
                "time" => match value.parse::<f32>() {
                    Ok(time) if time.is_finite() && time >= 0.0 => options.time = Some(time),
                    _ => {
                        return Err(format!(
                            "time `{value}`: give a finite number of seconds, 0 or more"
                        ))
                    }
                },
                "report" => options.report = value == "1" || value == "true",
                "screenshot" => match value.parse::<u32>() {
                    Ok(frames) if (1..=10_000).contains(&frames) => {
                        options.screenshot_after = Some(frames)
                    }
                    _ => {
                        return Err(format!(
                            "screenshot `{value}`: give the frame to take it at, 1 to 10000"
                        ))
                    }
                },
                "settings" => {
                    let plain = !value.is_empty()
                        && value
                            .chars()
                            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
                        && !value.starts_with('.');
                    if !plain {
                        return Err(format!(
                            "settings `{value}`: give a file name beside the page (letters, digits, - _ .)"
                        ));
                    }
                    options.settings_file = Some(value.to_string());
                }
                "lose" => match value.parse::<u32>() {
                    Ok(frame) if frame <= 10_000 => options.lose_device_after = Some(frame),
                    _ => return Err(format!("lose `{value}`: give a frame, 0 to 10000")),
                },
                "frames" => match value.parse::<u32>() {
                    Ok(frames) if (2..=10_000).contains(&frames) => options.timing_frames = frames,
                    _ => return Err(format!("frames `{value}`: give a count, 2 to 10000")),
                },
                "photons" => match value.parse::<u32>() {
                    Ok(photons) if (MIN_PHOTONS..=MAX_PHOTONS).contains(&photons) => {
                        options.photons = Some(photons)
                    }
                    _ => {
                        return Err(format!(
                            "photons `{value}`: give a count, {MIN_PHOTONS} to {MAX_PHOTONS}"
                        ))
                    }
                },
                "clouds" => match value.parse::<u32>() {
                    Ok(clouds) if (1..=MAX_VISIBLE_CLOUDS).contains(&clouds) => {
                        options.clouds = Some(clouds)
                    }
                    _ => {
                        return Err(format!(
                            "clouds `{value}`: give the most clouds a sky draws, 1 to {MAX_VISIBLE_CLOUDS}"
                        ))
                    }
                },
                other => {
                    return Err(format!(
                    "unknown option `{other}`: the options are preset, size, time, report, frames, settings, screenshot, lose, photons, clouds"
                ))
                }
            }
        }
        Ok(options)
    }

    /// The preset's settings, with the photons of `photons=N` and the clouds of `clouds=N`
    /// where given.
    pub fn settings(&self) -> Result<cumulo::Settings, String> {
        let mut settings = cumulo::presets::preset(&self.preset).map_err(|e| e.to_string())?;
        if let Some(photons) = self.photons {
            settings.physical.photons = photons;
        }
        if let Some(clouds) = self.clouds {
            settings.field.max_visible = clouds;
        }
        Ok(settings)
    }

    /// How the page's viewer starts.
    pub fn viewer_options(&self) -> Result<cumulo_viewer::ViewerOptions, String> {
        Ok(cumulo_viewer::ViewerOptions {
            settings: self.settings()?,
            cloud_size: self.size,
            time: self.time,
            exit_after_frames: self.screenshot_after,
            screenshot: self
                .screenshot_after
                .map(|_| "cumulo-screenshot.png".to_string()),
            lose_device_after: self.lose_device_after,
            ..cumulo_viewer::ViewerOptions::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_query_sets_the_page() {
        let options = PageOptions::from_query(
            "?preset=paper-fig8&size=640x360&time=1.5&report=1&frames=30&screenshot=3",
        )
        .expect("valid");
        assert_eq!(
            options,
            PageOptions {
                preset: "paper-fig8".into(),
                size: Some((640, 360)),
                time: Some(1.5),
                screenshot_after: Some(3),
                report: true,
                timing_frames: 30,
                settings_file: None,
                lose_device_after: None,
                photons: None,
                clouds: None,
            }
        );
        assert_eq!(
            PageOptions::from_query("").expect("empty"),
            PageOptions::default()
        );
    }

    #[test]
    fn the_query_starts_the_viewer() {
        let options =
            PageOptions::from_query("?preset=paper-fig8&size=320x180&time=2&screenshot=4&lose=7")
                .expect("valid");
        let viewer = options.viewer_options().expect("a preset");
        assert_eq!(
            viewer.settings,
            cumulo::presets::preset("paper-fig8").expect("preset")
        );
        assert_eq!(viewer.cloud_size, Some((320, 180)));
        assert_eq!(viewer.time, Some(2.0));
        assert_eq!(viewer.exit_after_frames, Some(4));
        assert_eq!(viewer.screenshot.as_deref(), Some("cumulo-screenshot.png"));
        assert_eq!(viewer.lose_device_after, Some(7));
        let fewer = PageOptions::from_query("?preset=sunset&photons=10000").expect("valid");
        let mut sunset = cumulo::presets::preset("sunset").expect("preset");
        assert_ne!(sunset.physical.photons, 10_000);
        sunset.physical.photons = 10_000;
        assert_eq!(fewer.viewer_options().expect("a preset").settings, sunset);
        let capped = PageOptions::from_query("?preset=overcast&clouds=24").expect("valid");
        let mut overcast = cumulo::presets::preset("overcast").expect("preset");
        assert_ne!(overcast.field.max_visible, 24);
        overcast.field.max_visible = 24;
        assert_eq!(
            capped.viewer_options().expect("a preset").settings,
            overcast
        );
        let plain = PageOptions::default().viewer_options().expect("default");
        assert_eq!(
            (plain.cloud_size, plain.time, plain.screenshot),
            (None, None, None)
        );
    }

    #[test]
    fn a_settings_file_is_read_or_refused_by_name() {
        let settings =
            settings_from_file_text("extends = \"paper-fig8\"\n[noise]\nopacity = 2.0\n")
                .expect("valid");
        assert_eq!(settings.noise.opacity, 2.0);
        let error = settings_from_file_text("[noise]\noctaves = 99\n").expect_err("bad");
        assert!(error.contains("noise.octaves"), "{error}");
    }

    #[test]
    fn a_bad_query_is_refused_by_name() {
        for (query, names) in [
            ("preset=nope", "nope"),
            ("size=0x10", "size"),
            ("size=640", "size"),
            ("size=5000x10", "size"),
            ("time=nan", "time"),
            ("time=-1", "time"),
            ("colour=red", "colour"),
            ("frames=1", "frames"),
            ("settings=../x.toml", "settings"),
            ("screenshot=0", "screenshot"),
            ("lose=x", "lose"),
            ("photons=9999", "photons"),
            ("photons=16777217", "photons"),
            ("photons=many", "photons"),
            ("clouds=0", "clouds"),
            ("clouds=1025", "clouds"),
            ("clouds=few", "clouds"),
        ] {
            let error = PageOptions::from_query(query).expect_err(query);
            assert!(error.contains(names), "{query}: {error}");
        }
    }
}
