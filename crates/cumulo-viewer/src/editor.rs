//! What the viewer's controls do to the settings, apart from any window: a draft that the
//! panels edit, applied to the renderer only when it validates, plus the billboard editing,
//! the sun's azimuth/elevation, settings files, and the clock.

use cumulo::scene::billboards;
use cumulo::settings::Billboard;
use cumulo::{presets, Settings};
use glam::Vec3;

/// The settings being edited, and the last ones that validated.
#[derive(Clone, Debug)]
pub struct SettingsEditor {
    /// What the panels show and change.
    pub draft: Settings,
    /// The last valid settings: what the renderer draws.
    pub applied: Settings,
    /// Why the draft was refused, or why a file could not be loaded or saved.
    pub error: Option<String>,
    /// A short note of the last thing done (saved, loaded, screenshot written).
    pub status: Option<String>,
}

impl SettingsEditor {
    /// An editor starting from valid `settings`.
    pub fn new(settings: Settings) -> Self {
        Self {
            draft: settings.clone(),
            applied: settings,
            error: None,
            status: None,
        }
    }

    /// Takes the draft if it is valid and differs from what is applied; returns whether the
    /// applied settings changed. An invalid draft keeps the applied settings and sets `error`.
    pub fn apply(&mut self) -> bool {
        if self.draft == self.applied {
            return false;
        }
        match self.draft.validate() {
            Ok(()) => {
                self.applied = self.draft.clone();
                self.error = None;
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                false
            }
        }
    }

    /// Replaces both draft and applied settings with a preset.
    pub fn load_preset(&mut self, name: &str) {
        match presets::preset(name) {
            Ok(settings) => {
                self.replace(settings);
                self.status = Some(format!("preset {name}"));
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Takes the settings of a file called `name`, or keeps the current ones and says why the
    /// file was refused.
    pub fn load(&mut self, name: &str, loaded: Result<Settings, String>) {
        match loaded {
            Ok(settings) => {
                self.replace(settings);
                self.status = Some(format!("loaded {name}"));
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Goes back to the settings the renderer draws (after it refused a loaded file).
    pub fn revert(&mut self) {
        self.draft = self.applied.clone();
    }

    fn replace(&mut self, settings: Settings) {
        self.draft = settings.clone();
        self.applied = settings;
        self.error = None;
    }

    /// Makes every random billboard a hand-placed one (`extra`), so each can be edited; the
    /// cloud does not change.
    pub fn bake_billboards(&mut self) {
        let baked = billboards(&self.draft);
        self.draft.billboards.count = 0;
        self.draft.billboards.extra = baked;
    }

    /// Replaces the cloud with `count` random billboards from `seed`.
    pub fn regenerate(&mut self, seed: u64, count: u32) {
        self.draft.billboards.seed = seed;
        self.draft.billboards.count = count;
        self.draft.billboards.extra.clear();
    }

    /// Adds a hand-placed billboard at the volume's center; returns its index in `extra`.
    pub fn add_billboard(&mut self) -> usize {
        self.draft.billboards.extra.push(Billboard {
            offset: [0.0; 3],
            radius: 2.0,
            density: 1.0,
        });
        self.draft.billboards.extra.len() - 1
    }

    /// Deletes hand-placed billboard `index`, if there is one.
    pub fn delete_billboard(&mut self, index: usize) {
        if index < self.draft.billboards.extra.len() {
            self.draft.billboards.extra.remove(index);
        }
    }

    /// The sun's direction from the volume center as (azimuth, elevation) in degrees:
    /// azimuth 0 along +X, 90 along +Z; elevation 90 straight up.
    pub fn sun_azimuth_elevation(&self) -> (f32, f32) {
        let local = Vec3::from(self.draft.sun.position) - Vec3::from(self.draft.volume.position);
        let horizontal = (local.x * local.x + local.z * local.z).sqrt();
        (
            local.z.atan2(local.x).to_degrees(),
            local.y.atan2(horizontal).to_degrees(),
        )
    }

    /// Places the sun at (azimuth, elevation) degrees around the volume center, keeping its
    /// distance.
    pub fn set_sun_azimuth_elevation(&mut self, azimuth: f32, elevation: f32) {
        let center = Vec3::from(self.draft.volume.position);
        let distance = (Vec3::from(self.draft.sun.position) - center)
            .length()
            .max(1.0);
        let (a, e) = (azimuth.to_radians(), elevation.to_radians());
        let direction = Vec3::new(e.cos() * a.cos(), e.sin(), e.cos() * a.sin());
        self.draft.sun.position = (center + direction * distance).into();
    }
}

/// Animation time: play/pause, speed and scrubbing.
#[derive(Clone, Debug, PartialEq)]
pub struct Clock {
    /// Seconds of animation time.
    pub time: f32,
    /// Whether time advances.
    pub playing: bool,
    /// Animation seconds per real second.
    pub speed: f32,
}

impl Default for Clock {
    fn default() -> Self {
        Self {
            time: 0.0,
            playing: true,
            speed: 1.0,
        }
    }
}

impl Clock {
    /// Advances by `real_seconds` of wall time when playing.
    pub fn advance(&mut self, real_seconds: f32) {
        if self.playing {
            self.time = (self.time + real_seconds * self.speed).max(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_edits_are_refused_and_the_renderer_keeps_the_last_valid_settings() {
        let mut editor = SettingsEditor::new(Settings::default());
        editor.draft.cone_trace.steps = 20;
        assert!(editor.apply());
        assert_eq!(editor.applied.cone_trace.steps, 20);
        editor.draft.noise.min_steps = 9;
        editor.draft.noise.max_steps = 3;
        assert!(!editor.apply());
        assert_eq!(editor.applied.noise.max_steps, 8);
        let error = editor.error.clone().expect("an error");
        assert!(error.contains("noise.max_steps"), "{error}");
        assert!(!editor.apply(), "an unchanged draft applies nothing");
    }

    /// Revert throws the draft away for the settings the renderer draws.
    #[test]
    fn revert_goes_back_to_the_applied_settings() {
        let mut editor = SettingsEditor::new(Settings::default());
        editor.draft.noise.opacity = 7.5;
        editor.revert();
        assert_eq!(editor.draft, editor.applied);
    }

    /// The sun is placed by azimuth and elevation around the volume's centre (not the
    /// origin), at its distance from that centre, and reads back the same angles.
    #[test]
    fn the_sun_turns_around_the_volume_centre() {
        let mut settings = Settings::default();
        settings.volume.position = [30.0, -4.0, 12.0];
        settings.sun.position = [30.0, 46.0, 12.0];
        let mut editor = SettingsEditor::new(settings);
        editor.set_sun_azimuth_elevation(120.0, 25.0);
        let centre = glam::Vec3::new(30.0, -4.0, 12.0);
        let sun = glam::Vec3::from(editor.draft.sun.position);
        assert!((sun.distance(centre) - 50.0).abs() < 1e-3, "{sun}");
        let (azimuth, elevation) = editor.sun_azimuth_elevation();
        assert!((azimuth - 120.0).abs() < 1e-3 && (elevation - 25.0).abs() < 1e-3);
    }

    #[test]
    fn baking_keeps_the_cloud_and_makes_every_billboard_editable() {
        let mut editor = SettingsEditor::new(Settings::default());
        let before = cumulo::scene::cloud_spheres(&editor.draft);
        editor.bake_billboards();
        assert_eq!(editor.draft.billboards.count, 0);
        assert_eq!(editor.draft.billboards.extra.len(), 200);
        assert_eq!(cumulo::scene::cloud_spheres(&editor.draft), before);
        let index = editor.add_billboard();
        editor.draft.billboards.extra[index].offset = [1.0, 2.0, 3.0];
        assert_eq!(editor.draft.billboards.extra.len(), 201);
        editor.delete_billboard(0);
        editor.delete_billboard(999);
        assert_eq!(editor.draft.billboards.extra.len(), 200);
        assert!(editor.apply());
        editor.regenerate(5, 12);
        assert!(editor.apply());
        assert_eq!(cumulo::scene::cloud_spheres(&editor.applied).len(), 12);
    }

    #[test]
    fn sun_azimuth_and_elevation_round_trip() {
        let mut editor = SettingsEditor::new(Settings::default());
        editor.set_sun_azimuth_elevation(30.0, 45.0);
        let (azimuth, elevation) = editor.sun_azimuth_elevation();
        assert!((azimuth - 30.0).abs() < 1e-3 && (elevation - 45.0).abs() < 1e-3);
        editor.set_sun_azimuth_elevation(0.0, 90.0);
        assert!(
            editor.apply(),
            "straight overhead is valid: {:?}",
            editor.error
        );
    }

    #[test]
    fn a_refused_file_keeps_the_settings_and_says_why() {
        let mut editor = SettingsEditor::new(Settings::default());
        editor.draft.noise.octaves = 6;
        assert!(editor.apply());
        let text = "[noise]\noctaves = 99\n";
        let refused = cumulo::presets::settings_from_toml(text, "bad.toml", &mut |_| None)
            .map_err(|e| e.to_string());
        editor.load("bad.toml", refused);
        assert_eq!(editor.applied.noise.octaves, 6);
        let error = editor.error.clone().unwrap_or_default();
        assert!(error.contains("noise.octaves"), "{error}");
        let saved = editor.applied.to_toml_string();
        let mut other = SettingsEditor::new(Settings::default());
        let read = cumulo::presets::settings_from_toml(&saved, "good.toml", &mut |_| None)
            .map_err(|e| e.to_string());
        other.load("good.toml", read);
        assert_eq!(other.applied, editor.applied);
        assert_eq!(other.status.as_deref(), Some("loaded good.toml"));
    }

    #[test]
    fn the_clock_plays_pauses_and_scales() {
        let mut clock = Clock::default();
        clock.advance(0.5);
        clock.speed = 4.0;
        clock.advance(0.25);
        assert!((clock.time - 1.5).abs() < 1e-6);
        clock.playing = false;
        clock.advance(10.0);
        assert!((clock.time - 1.5).abs() < 1e-6);
    }
}
