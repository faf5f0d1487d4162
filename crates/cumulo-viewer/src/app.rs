//! The viewer window: panels on the left, the cloud in the middle, rendered every frame through
//! the library's own entry point into an offscreen texture that egui shows.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use cumulo::{presets, Camera, DebugView, Renderer, Target, VoxelViewOptions};
use eframe::egui::{self, Color32, Key, Pos2, Rect, Sense, Stroke, Vec2};
use eframe::{egui_wgpu, wgpu};

use crate::camera::{CameraController, CameraMode, FlyInput};
use crate::editor::{Clock, SettingsEditor};
use crate::panels::{self, BillboardSelection};
use crate::readback::Readback;
use crate::world::World;
use crate::{png_bytes, Platform, ViewerOptions};

/// What a cloud image on its way back to the CPU is for.
enum ReadFor {
    /// "Cloud only": saved as a PNG under this name.
    Save(String),
    /// Handed to the platform ([`Platform::cloud_frame`]).
    Platform,
}

/// The cloud's offscreen image: a unorm texture the renderer draws the paper's values into and
/// egui samples as it is (egui treats texture bytes as gamma-encoded, so it shows exactly those
/// values).
struct CloudImage {
    texture: wgpu::Texture,
    render_view: wgpu::TextureView,
    texture_id: egui::TextureId,
    size: [u32; 2],
}

impl CloudImage {
    fn create_texture(device: &wgpu::Device, size: [u32; 2]) -> (wgpu::Texture, wgpu::TextureView) {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("Viewer::cloud_image"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        (texture, view)
    }

    fn new(render_state: &egui_wgpu::RenderState, size: [u32; 2]) -> Self {
        let (texture, render_view) = Self::create_texture(&render_state.device, size);
        let texture_id = render_state.renderer.write().register_native_texture(
            &render_state.device,
            &render_view,
            wgpu::FilterMode::Linear,
        );
        Self {
            texture,
            render_view,
            texture_id,
            size,
        }
    }

    /// Makes the image `size` pixels, keeping its egui id.
    fn resize(&mut self, render_state: &egui_wgpu::RenderState, size: [u32; 2]) {
        if self.size == size {
            return;
        }
        let (texture, render_view) = Self::create_texture(&render_state.device, size);
        render_state
            .renderer
            .write()
            .update_egui_texture_from_wgpu_texture(
                &render_state.device,
                &render_view,
                wgpu::FilterMode::Linear,
                self.texture_id,
            );
        self.texture = texture;
        self.render_view = render_view;
        self.size = size;
    }

    fn target(&self) -> Target<'_> {
        Target {
            view: &self.render_view,
            width: self.size[0],
            height: self.size[1],
        }
    }
}

/// What the view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ViewMode {
    Cloud,
    Debug(DebugView),
    Voxels,
}

/// The viewer's state.
pub struct ViewerApp {
    render_state: egui_wgpu::RenderState,
    renderer: Renderer,
    /// The demo world around the clouds (`[terrain]`, `--scene valley`).
    world: World,
    editor: SettingsEditor,
    camera: CameraController,
    clock: Clock,
    /// Hours of the day per second while the time of day plays (0: still).
    day_hours_per_second: f32,
    selection: BillboardSelection,
    view_mode: ViewMode,
    inset: Option<DebugView>,
    show_quads: bool,
    voxel_view: VoxelViewOptions,
    cloud: Option<CloudImage>,
    inset_image: Option<CloudImage>,
    file_path: String,
    frame_seconds: VecDeque<f32>,
    frames: u32,
    vsync: bool,
    options: ViewerOptions,
    wgpu_errors: Arc<Mutex<Vec<String>>>,
    /// How many of `wgpu_errors` the platform has heard of.
    errors_told: usize,
    screenshot: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
    screenshot_name: Option<String>,
    screenshot_count: u32,
    /// Cloud images being read back.
    readbacks: Vec<(Readback, ReadFor)>,
    exit_requested: bool,
    /// Set by wgpu when the device is lost: the viewer then says so and closes.
    device_lost: Arc<Mutex<Option<String>>>,
    /// Where files go and come from.
    platform: Box<dyn Platform>,
    /// A settings file just taken, whose outcome the platform hears after it is applied.
    loaded_file: Option<String>,
}

impl ViewerApp {
    /// Creates the renderer on eframe's device; refuses an adapter that cannot run the passes.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        options: ViewerOptions,
        platform: Box<dyn Platform>,
    ) -> anyhow::Result<Self> {
        let render_state = cc
            .wgpu_render_state
            .clone()
            .ok_or_else(|| anyhow::anyhow!("eframe started without its wgpu renderer"))?;
        Renderer::check_adapter(&render_state.adapter)?;
        let wgpu_errors = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&wgpu_errors);
        render_state
            .device
            .on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
                log_error(&format!("wgpu error: {error}"));
                if let Ok(mut errors) = sink.lock() {
                    errors.push(error.to_string());
                }
            }));
        let _ = crate::VIEWER_DEVICE.set(render_state.device.clone());
        let device_lost = Arc::new(Mutex::new(None));
        let lost = Arc::clone(&device_lost);
        render_state
            .device
            .set_device_lost_callback(move |reason, message| {
                crate::DEVICE_LOST.store(true, std::sync::atomic::Ordering::SeqCst);
                if let Ok(mut lost) = lost.lock() {
                    *lost = Some(format!("{reason:?}: {message}"));
                }
            });
        // Dark panels everywhere (a browser would otherwise follow its light scheme): the
        // cloud reads best beside them.
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        let settings = options.settings.clone();
        let renderer = Renderer::new(
            &render_state.device,
            &render_state.queue,
            wgpu::TextureFormat::Rgba8Unorm,
            &settings,
        )?;
        // A sky is flown through; one cloud is orbited.
        let mode = if settings.field.enabled {
            CameraMode::Fly
        } else {
            CameraMode::Orbit
        };
        let camera = CameraController::new(&Camera::from(&settings.camera), mode);
        let world = World::new(
            &render_state.device,
            wgpu::TextureFormat::Rgba8Unorm,
            &settings,
        );
        Ok(Self {
            render_state,
            renderer,
            world,
            editor: SettingsEditor::new(settings),
            camera,
            clock: match options.time {
                Some(time) => Clock {
                    time,
                    playing: false,
                    speed: 1.0,
                },
                None => Clock::default(),
            },
            day_hours_per_second: 0.0,
            selection: BillboardSelection::default(),
            view_mode: ViewMode::Cloud,
            inset: None,
            show_quads: options.show_quads,
            voxel_view: VoxelViewOptions::default(),
            cloud: None,
            inset_image: None,
            file_path: "cumulo-settings.toml".into(),
            frame_seconds: VecDeque::new(),
            frames: 0,
            vsync: options.vsync,
            options,
            wgpu_errors,
            errors_told: 0,
            screenshot: Arc::new(Mutex::new(None)),
            screenshot_name: None,
            screenshot_count: 0,
            readbacks: Vec::new(),
            exit_requested: false,
            device_lost,
            platform,
            loaded_file: None,
        })
    }

    /// Hands the draft to the renderer when it validates; keeps the renderer's settings on
    /// any refusal, with the reason shown.
    fn apply_settings(&mut self) {
        self.apply_draft();
        if let Some(name) = self.loaded_file.take() {
            if self.renderer.settings() == &self.editor.applied {
                self.platform.settings_file_outcome(&name, Ok(()));
            } else {
                // The renderer refused the file (a limit of this device): back to what it draws.
                self.editor.revert();
                let error = self.editor.error.clone().unwrap_or_default();
                self.platform.settings_file_outcome(&name, Err(&error));
            }
        }
    }

    /// A settings file that has arrived: taken when it is valid, refused by name when not.
    fn take_settings_file(&mut self) {
        if let Some((name, loaded)) = self.platform.take_settings_file() {
            self.load(name, loaded);
        }
    }

    /// A sphere list that has arrived: the cloud's billboards, its box fitted around them, when
    /// it fits these settings; refused by name when not, the cloud kept.
    fn take_sphere_list(&mut self) {
        let Some((name, loaded)) = self.platform.take_sphere_list() else {
            return;
        };
        let applied = loaded.and_then(|list| {
            let mut settings = self.editor.applied.clone();
            Arc::new(list)
                .apply(&mut settings)
                .map(|()| settings)
                .map_err(|e| e.to_string())
        });
        self.load(name, applied);
    }

    /// An OpenVDB file that has arrived: its grid `source.vdb_grid` the cloud, in physical
    /// lighting, when it reads and fits; refused by name when not, the cloud kept.
    fn take_vdb_file(&mut self) {
        let Some((name, bytes)) = self.platform.take_vdb_file() else {
            return;
        };
        let mut told = None;
        let applied = bytes.and_then(|bytes| {
            let mut settings = self.editor.applied.clone();
            let grid = cumulo::vdb::DensityGrid::read(&name, &bytes, &settings.source.vdb_grid)
                .map_err(|e| e.to_string())?;
            let [x, y, z] = grid.dims();
            told = Some(format!(
                "loaded {name}: grid {:?}, {x}x{y}x{z} voxels, {} active, {:.1} MiB",
                grid.grid,
                grid.active_voxels,
                grid.memory_bytes() as f64 / f64::from(1 << 20)
            ));
            Arc::new(grid)
                .apply(&mut settings)
                .map(|()| settings)
                .map_err(|e| e.to_string())
        });
        let loaded = applied.is_ok();
        self.load(name, applied);
        if loaded {
            // What was read and what it takes, in place of "loaded NAME".
            self.editor.status = told;
        }
    }

    /// A weather file that arrived: its map made the sky's (`field.weather`), or, for
    /// settings of one cloud or a file that does not read, the sky kept and the reason shown.
    fn take_weather_file(&mut self) {
        let Some((name, bytes)) = self.platform.take_weather_file() else {
            return;
        };
        let applied = bytes.and_then(|bytes| {
            let mut settings = self.editor.applied.clone();
            if !settings.field.enabled {
                return Err(format!(
                    "weather file {name}: a weather map drives a sky, and these settings draw \
                     one cloud (field.enabled = false); allowed: a sky's settings (load a sky \
                     preset first)"
                ));
            }
            cumulo::netcdf::apply_weather_file(&mut settings, &name, &bytes)?;
            Ok(settings)
        });
        self.load(name, applied);
    }

    /// Settings from the file `name` handed to the editor (applied next frame), or its refusal
    /// reported and shown.
    fn load(&mut self, name: String, loaded: Result<cumulo::Settings, String>) {
        match loaded {
            Ok(settings) => {
                self.editor.load(&name, Ok(settings));
                self.loaded_file = Some(name);
            }
            Err(error) => {
                self.platform.settings_file_outcome(&name, Err(&error));
                self.editor.load(&name, Err(error));
            }
        }
    }

    fn apply_draft(&mut self) {
        let reset_camera = self.editor.applied.camera != self.renderer.settings().camera;
        self.editor.apply();
        if self.renderer.settings() == &self.editor.applied {
            return;
        }
        let device = &self.render_state.device;
        let queue = &self.render_state.queue;
        if let Err(e) = self
            .renderer
            .set_settings(device, queue, &self.editor.applied)
        {
            self.editor.error = Some(e.to_string());
            self.editor.applied = self.renderer.settings().clone();
            return;
        }
        self.world.set_settings(device, &self.editor.applied);
        if reset_camera {
            self.camera =
                CameraController::new(&Camera::from(&self.editor.applied.camera), self.camera.mode);
        }
    }

    /// The live camera written back into the settings (so Save keeps the view).
    fn store_camera(&mut self) {
        self.camera.store(&mut self.editor.draft.camera);
        self.camera.store(&mut self.editor.applied.camera);
        // The renderer draws from the controller; keep its settings in step so no reset follows.
        let _ = self.renderer.set_settings(
            &self.render_state.device,
            &self.render_state.queue,
            &self.editor.applied,
        );
    }

    fn handle_keys(&mut self, ctx: &egui::Context) {
        let (screenshot, cloud_only) = ctx.input(|i| (i.key_pressed(Key::F12), i.modifiers.shift));
        if screenshot {
            self.request_screenshot(ctx, !cloud_only, None);
        }
        if ctx.egui_wants_keyboard_input() || self.camera.mode != CameraMode::Fly {
            return;
        }
        let input = ctx.input(|i| {
            let axis = |plus: &[Key], minus: &[Key]| {
                let down = |keys: &[Key]| keys.iter().any(|k| i.key_down(*k));
                f32::from(u8::from(down(plus))) - f32::from(u8::from(down(minus)))
            };
            FlyInput {
                forward: axis(&[Key::W], &[Key::S]),
                right: axis(&[Key::D], &[Key::A]),
                up: axis(&[Key::Space, Key::E, Key::R], &[Key::C, Key::Q]),
                fast: i.modifiers.shift,
            }
        });
        let dt = ctx.input(|i| i.stable_dt).min(0.1);
        self.camera.fly(input, dt);
    }

    /// Saves a PNG: the whole window (with the UI) or the cloud alone.
    fn request_screenshot(&mut self, ctx: &egui::Context, with_ui: bool, name: Option<String>) {
        let name = name.unwrap_or_else(|| {
            self.screenshot_count += 1;
            format!("cumulo-screenshot-{:03}.png", self.screenshot_count)
        });
        if with_ui {
            let slot = Arc::clone(&self.screenshot);
            self.screenshot_name = Some(name);
            ctx.request_screenshot(move |image| {
                if let Ok(mut slot) = slot.lock() {
                    *slot = Some(image);
                }
            });
            ctx.request_repaint();
        } else if let Some(cloud) = &self.cloud {
            let read = Readback::start(
                &self.render_state.device,
                &self.render_state.queue,
                &cloud.texture,
            );
            self.readbacks.push((read, ReadFor::Save(name)));
        }
    }

    /// Saves `rgba` as a PNG through the platform; returns what the status line says.
    fn save_png(
        &mut self,
        name: &str,
        width: u32,
        height: u32,
        rgba: &[u8],
    ) -> Result<String, String> {
        let result = png_bytes(width, height, rgba)
            .map_err(|e| format!("{e:#}"))
            .and_then(|bytes| self.platform.save(name, &bytes));
        self.report(&result);
        result
    }

    fn report(&mut self, result: &Result<String, String>) {
        match result {
            Ok(done) => self.editor.status = Some(done.clone()),
            Err(e) => self.editor.error = Some(e.clone()),
        }
    }

    /// Writes a screenshot that has arrived; closes the window after an automated one.
    fn finish_screenshot(&mut self, ctx: &egui::Context) {
        let Some(image) = self.screenshot.lock().ok().and_then(|mut slot| slot.take()) else {
            return;
        };
        let Some(name) = self.screenshot_name.take() else {
            return;
        };
        let pixels: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
        let [width, height] = image.size;
        let result = self.save_png(&name, width as u32, height as u32, &pixels);
        if self.exit_requested {
            match &result {
                Ok(done) => println!("{done}"),
                Err(e) => log_error(&format!("error: {e}")),
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// Tells the platform of the GPU errors reported since the last frame.
    fn tell_gpu_errors(&mut self) {
        let new: Vec<String> = match self.wgpu_errors.lock() {
            Ok(errors) => errors.iter().skip(self.errors_told).cloned().collect(),
            Err(_) => return,
        };
        self.errors_told += new.len();
        for error in new {
            self.platform.gpu_error(&error);
        }
    }

    /// Hands on the cloud images that have come back from the GPU.
    fn finish_readbacks(&mut self) {
        let device = self.render_state.device.clone();
        let mut waiting = Vec::new();
        for (read, purpose) in std::mem::take(&mut self.readbacks) {
            match (read.try_finish(&device), purpose) {
                (None, purpose) => waiting.push((read, purpose)),
                (Some(Ok(pixels)), ReadFor::Save(name)) => {
                    let _ = self.save_png(&name, pixels.width, pixels.height, &pixels.rgba);
                }
                (Some(Ok(pixels)), ReadFor::Platform) => self.platform.cloud_frame(&pixels),
                (Some(Err(e)), _) => self.editor.error = Some(e),
            }
        }
        self.readbacks = waiting;
    }

    fn top_bar(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        ui.horizontal_wrapped(|ui| {
            let mut chosen = None;
            egui::ComboBox::from_id_salt("preset")
                .selected_text("Presets")
                .show_ui(ui, |ui| {
                    for name in presets::NAMES {
                        if ui.button(name).clicked() {
                            chosen = Some(name);
                        }
                    }
                });
            if let Some(name) = chosen {
                self.editor.load_preset(name);
            }
            ui.add(egui::TextEdit::singleline(&mut self.file_path).desired_width(180.0))
                .on_hover_text(self.platform.file_field_hint());
            if ui.button("Load").clicked() {
                self.platform.open_settings_file(&self.file_path);
            }
            if ui.button("Save").clicked() {
                self.store_camera();
                // A `.csv` or `.json` name saves the cloud's billboards as a sphere list.
                let text = if crate::is_sphere_list(&self.file_path) {
                    let spheres = cumulo::scene::billboards(&self.editor.applied);
                    if self.file_path.to_ascii_lowercase().ends_with(".json") {
                        Ok(cumulo::spheres::SphereList::to_json(&spheres))
                    } else {
                        Ok(cumulo::spheres::SphereList::to_csv(&spheres))
                    }
                } else if crate::is_vdb_file(&self.file_path) {
                    Err(format!(
                        "{}: Save writes settings (.toml) or the billboards as a sphere list \
                         (.csv, .json); a VDB file is read, not written",
                        self.file_path
                    ))
                } else {
                    Ok(self.editor.applied.to_toml_string())
                };
                let result =
                    text.and_then(|text| self.platform.save(&self.file_path, text.as_bytes()));
                self.report(&result);
            }
            ui.separator();
            if ui
                .button("Screenshot")
                .on_hover_text("F12; Shift+F12: the cloud only")
                .clicked()
            {
                self.request_screenshot(ui.ctx(), true, None);
            }
            if ui.button("Cloud only").clicked() {
                self.request_screenshot(ui.ctx(), false, None);
            }
            ui.separator();
            let mut mode = self.camera.mode;
            ui.selectable_value(&mut mode, CameraMode::Orbit, "Orbit");
            ui.selectable_value(&mut mode, CameraMode::Fly, "Fly");
            self.camera.set_mode(mode);
            if ui.button("Reset view").clicked() {
                self.camera =
                    CameraController::new(&Camera::from(&self.editor.applied.camera), mode);
            }
            ui.separator();
            let play = if self.clock.playing { "Pause" } else { "Play" };
            if ui.button(play).clicked() {
                self.clock.playing = !self.clock.playing;
            }
            ui.add(
                egui::Slider::new(&mut self.clock.speed, 0.0..=100.0)
                    .logarithmic(true)
                    .text("speed"),
            );
            ui.add(
                egui::Slider::new(&mut self.clock.time, 0.0..=7200.0)
                    .logarithmic(true)
                    .text("time s"),
            );
            if ui.checkbox(&mut self.vsync, "vsync").changed() {
                frame.set_wgpu_surface_config(crate::surface_config(self.vsync));
            }
        });
        if let Some(error) = &self.editor.error {
            ui.colored_label(Color32::from_rgb(255, 110, 110), error);
        } else if let Some(status) = &self.editor.status {
            ui.label(status);
        }
    }

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            egui::CollapsingHeader::new("Sun")
                .default_open(true)
                .show(ui, |ui| panels::sun(ui, &mut self.editor));
            egui::CollapsingHeader::new("Volume")
                .show(ui, |ui| panels::volume(ui, &mut self.editor));
            egui::CollapsingHeader::new("Billboards").show(ui, |ui| {
                panels::billboards(ui, &mut self.editor, &mut self.selection)
            });
            egui::CollapsingHeader::new("Lighting")
                .show(ui, |ui| panels::lighting(ui, &mut self.editor));
            egui::CollapsingHeader::new("Cone trace")
                .default_open(true)
                .show(ui, |ui| panels::cone_trace(ui, &mut self.editor));
            egui::CollapsingHeader::new("Noise").show(ui, |ui| panels::noise(ui, &mut self.editor));
            egui::CollapsingHeader::new("Sky")
                .default_open(self.editor.applied.field.enabled)
                .show(ui, |ui| panels::sky(ui, &mut self.editor));
            egui::CollapsingHeader::new("Time of day").show(ui, |ui| {
                panels::daylight(ui, &mut self.editor, &mut self.day_hours_per_second)
            });
            egui::CollapsingHeader::new("World").show(ui, |ui| panels::world(ui, &mut self.editor));
            egui::CollapsingHeader::new("Camera").show(ui, |ui| self.camera_panel(ui));
            egui::CollapsingHeader::new("Performance").show(ui, |ui| self.performance_panel(ui));
            egui::CollapsingHeader::new("Debug").show(ui, |ui| self.debug_panel(ui));
            egui::CollapsingHeader::new("Stats")
                .default_open(true)
                .show(ui, |ui| self.stats_panel(ui));
        });
    }

    fn camera_panel(&mut self, ui: &mut egui::Ui) {
        let camera = &mut self.camera;
        let mut fov = camera.fov_y_radians.to_degrees();
        if ui
            .add(egui::Slider::new(&mut fov, 1.0..=170.0).text("vertical field of view °"))
            .changed()
        {
            camera.fov_y_radians = fov.to_radians();
        }
        ui.add(
            egui::Slider::new(&mut camera.near, 0.001..=10.0)
                .logarithmic(true)
                .text("near"),
        );
        ui.add(
            egui::Slider::new(&mut camera.far, 10.0..=100_000.0)
                .logarithmic(true)
                .text("far"),
        );
        camera.far = camera.far.max(camera.near * 2.0);
        ui.checkbox(&mut camera.paper_framing, "paper framing")
            .on_hover_text(
                "The reference's stretched framing, to lay the view over the paper's figures: \
                 45 read as radians (about 58.3° vertical) and the aspect ratio in integers",
            );
        ui.label("Save keeps this view in the settings' [camera].");
    }

    fn performance_panel(&mut self, ui: &mut egui::Ui) {
        let performance = &mut self.editor.draft.performance;
        ui.checkbox(
            &mut performance.light_volume,
            "light volume (one cone trace per voxel)",
        );
        ui.checkbox(
            &mut performance.early_termination,
            "front to back, skip opaque pixels",
        );
        ui.add(egui::Slider::new(&mut performance.opaque_alpha, 0.9..=1.0).text("opaque at alpha"));
        ui.add(
            egui::Slider::new(&mut performance.batch_size, 1..=256)
                .logarithmic(true)
                .text("billboards per batch"),
        );
        ui.horizontal(|ui| {
            ui.label("render scale");
            for (scale, name) in [(1.0, "1"), (0.5, "1/2"), (0.25, "1/4")] {
                ui.selectable_value(&mut performance.render_scale, scale, name);
            }
        });
        ui.add(
            egui::Slider::new(&mut performance.render_scale, 0.25..=1.0)
                .text("clouds' share of the resolution"),
        );
        ui.horizontal(|ui| {
            ui.label("temporal reuse");
            for (phases, name) in [(1, "off"), (4, "1 of 2x2"), (16, "1 of 4x4")] {
                ui.selectable_value(&mut performance.temporal_phases, phases, name);
            }
        })
        .response
        .on_hover_text(
            "Draw one pixel of every block a frame and reuse the earlier frames for the rest \
             (reprojected, clamped to this frame's neighbourhood).",
        );
        ui.checkbox(
            &mut performance.march_jitter,
            "jitter the physical march (with temporal reuse)",
        );
        ui.add(
            egui::Slider::new(&mut performance.revoxelize_voxels, 0.0..=4.0)
                .text("re-voxelize past (voxels)"),
        )
        .on_hover_text(
            "Re-voxelize a cloud only when its billboards or its lit side moved by more than \
             this many voxels since; 0: every cloud every frame, as the paper does.",
        );
        ui.add(
            egui::Slider::new(
                &mut performance.grids_per_frame,
                0..=cumulo::settings::MAX_GRIDS_PER_FRAME.min(64),
            )
            .text("physical grids a frame"),
        )
        .on_hover_text(
            "Physical lighting in a sky, when re-voxelizing past a distance: at most this many \
             clouds make their grids a frame, in turn (0: no limit).",
        );
        if ui.button("first implementation").clicked() {
            *performance = cumulo::PerformanceSettings::first_implementation();
        }
        ui.label("Compare the GPU times in Stats.");
    }

    fn debug_panel(&mut self, ui: &mut egui::Ui) {
        ui.checkbox(
            &mut self.editor.draft.debug.voxelize,
            "re-voxelize every frame",
        );
        ui.label("view:");
        ui.selectable_value(&mut self.view_mode, ViewMode::Cloud, "cloud");
        for (name, view) in DebugView::ALL {
            ui.selectable_value(
                &mut self.view_mode,
                ViewMode::Debug(view),
                format!("{name} (full)"),
            );
        }
        ui.selectable_value(&mut self.view_mode, ViewMode::Voxels, "voxels (Figure 3)");
        ui.checkbox(&mut self.voxel_view.outlines, "voxel outlines");
        ui.add(egui::Slider::new(&mut self.voxel_view.alpha, 0.05..=1.0).text("voxel alpha"));
        ui.label("inset:");
        ui.selectable_value(&mut self.inset, None, "none");
        for (name, view) in DebugView::ALL {
            ui.selectable_value(&mut self.inset, Some(view), name);
        }
        ui.checkbox(&mut self.show_quads, "billboard quads (outlines)");
    }

    fn stats_panel(&mut self, ui: &mut egui::Ui) {
        let mean = self.frame_seconds.iter().sum::<f32>() / self.frame_seconds.len().max(1) as f32;
        ui.label(format!(
            "{:.1} fps, {:.2} ms per frame",
            1.0 / mean.max(1e-6),
            mean * 1000.0
        ));
        let p = self.camera.position;
        ui.label(format!("camera ({:.2}, {:.2}, {:.2})", p.x, p.y, p.z));
        match self.renderer.cloudscape() {
            Some(sky) => {
                let stats = sky.stats();
                ui.label(format!(
                    "{} clouds: {} drawn, {} outside the view, {} beyond the most drawn",
                    stats.clouds, stats.drawn, stats.culled, stats.capped
                ));
                ui.label(format!(
                    "by level of detail {:?}; {} slots, {:.1} MB",
                    stats.per_lod,
                    stats.slots,
                    self.renderer.gpu_bytes() as f64 / 1e6
                ));
            }
            None => {
                ui.label(format!("{} billboards", self.renderer.spheres().len()));
            }
        }
        let info = self.render_state.adapter.get_info();
        ui.label(format!("{} ({:?})", info.name, info.backend));
        match self.renderer.gpu_timings() {
            Some(timings) => {
                ui.label(format!("GPU {:.2} ms per frame:", timings.total()));
                for (name, ms) in cumulo::timing::TIMED_PASSES
                    .iter()
                    .zip(timings.milliseconds)
                {
                    ui.label(format!("  {name}: {ms:.2} ms"));
                }
            }
            None => {
                ui.label("GPU times: none (no timestamp queries on this adapter)");
            }
        }
        let errors = self.wgpu_errors.lock().map(|e| e.len()).unwrap_or(0);
        if errors > 0 {
            ui.colored_label(
                Color32::from_rgb(255, 110, 110),
                format!("{errors} wgpu errors (see the terminal or the browser's console)"),
            );
        }
    }

    /// Draws the cloud (or a debug view) into the offscreen image at the view's size.
    fn render_view(&mut self, size: [u32; 2]) {
        let render_state = self.render_state.clone();
        match &mut self.cloud {
            Some(cloud) => cloud.resize(&render_state, size),
            None => self.cloud = Some(CloudImage::new(&render_state, size)),
        }
        let Some(cloud) = &self.cloud else { return };
        let camera = self.camera.camera();
        let device = &render_state.device;
        let queue = &render_state.queue;
        let mut encoder = device.create_command_encoder(&Default::default());
        let result = match self.view_mode {
            ViewMode::Cloud => self.world.render(
                device,
                queue,
                &mut encoder,
                &mut self.renderer,
                &cloud.target(),
                &camera,
                self.clock.time,
            ),
            ViewMode::Debug(view) => self.renderer.render_debug(
                queue,
                &mut encoder,
                &cloud.target(),
                &camera,
                self.clock.time,
                view,
            ),
            ViewMode::Voxels => self.renderer.render_voxels(
                device,
                queue,
                &mut encoder,
                &cloud.target(),
                &camera,
                self.clock.time,
                self.voxel_view,
            ),
        };
        if let Some(view) = self.inset {
            let inset_size = [(size[0] / 4).max(1), (size[0] / 4).max(1)];
            match &mut self.inset_image {
                Some(image) => image.resize(&render_state, inset_size),
                None => self.inset_image = Some(CloudImage::new(&render_state, inset_size)),
            }
            if let Some(image) = &self.inset_image {
                let _ = self.renderer.render_debug(
                    queue,
                    &mut encoder,
                    &image.target(),
                    &camera,
                    self.clock.time,
                    view,
                );
            }
        }
        queue.submit([encoder.finish()]);
        self.renderer.after_submit();
        if let Err(e) = result {
            self.editor.error = Some(e.to_string());
        }
        if self.platform.frame_drawn(self.frames) {
            let read = Readback::start(device, queue, &cloud.texture);
            self.readbacks.push((read, ReadFor::Platform));
        }
    }

    fn central_view(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        let pixels_per_point = ui.ctx().pixels_per_point();
        let size = [
            (rect.width() * pixels_per_point).round() as u32,
            (rect.height() * pixels_per_point).round() as u32,
        ];
        if size[0] == 0 || size[1] == 0 {
            return; // minimised or squeezed to nothing: nothing to draw
        }
        let size = self
            .options
            .cloud_size
            .map_or(size, |(width, height)| [width, height]);
        if response.dragged() {
            let delta = response.drag_delta();
            if ui.input(|i| i.modifiers.ctrl) {
                // Ctrl+drag moves the sun around the cloud.
                let (azimuth, elevation) = self.editor.sun_azimuth_elevation();
                self.editor.set_sun_azimuth_elevation(
                    azimuth + delta.x * 0.3,
                    (elevation - delta.y * 0.3).clamp(-89.0, 90.0),
                );
            } else {
                self.camera.drag(delta.x, delta.y);
            }
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll / 50.0);
            }
        }
        self.render_view(size);
        let painter = ui.painter_at(rect);
        let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
        if let Some(cloud) = &self.cloud {
            painter.image(cloud.texture_id, rect, uv, Color32::WHITE);
        }
        if let (Some(_), Some(image)) = (self.inset, &self.inset_image) {
            let side = rect.width() / 4.0;
            let inset = Rect::from_min_size(
                rect.right_top() + Vec2::new(-side - 8.0, 8.0),
                Vec2::splat(side),
            );
            painter.image(image.texture_id, inset, uv, Color32::WHITE);
        }
        self.draw_overlays(&painter, rect);
    }

    /// The selected billboard's outline, and every billboard's quad when asked (Figure 1a).
    fn draw_overlays(&self, painter: &egui::Painter, rect: Rect) {
        let camera = self.camera.camera();
        let clip_from_world = camera.clip_from_world(rect.width() / rect.height());
        let right = (camera.target - camera.position)
            .cross(glam::Vec3::Y)
            .normalize_or(glam::Vec3::Z);
        let up = right
            .cross(camera.target - camera.position)
            .normalize_or(glam::Vec3::Y);
        let to_screen = |world: glam::Vec3| -> Option<Pos2> {
            let clip = clip_from_world * world.extend(1.0);
            (clip.w > 0.0).then(|| {
                let ndc = clip.truncate() / clip.w;
                Pos2::new(
                    rect.left() + (ndc.x * 0.5 + 0.5) * rect.width(),
                    rect.top() + (0.5 - ndc.y * 0.5) * rect.height(),
                )
            })
        };
        let spheres = self.renderer.spheres();
        if self.show_quads {
            let stroke = Stroke::new(1.0, Color32::from_rgba_unmultiplied(255, 80, 80, 160));
            for sphere in spheres {
                let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .map(|(x, y)| to_screen(sphere.center + (right * x + up * y) * sphere.radius));
                if let [Some(a), Some(b), Some(c), Some(d)] = corners {
                    painter.add(egui::Shape::closed_line(vec![a, b, c, d], stroke));
                }
            }
        }
        let random = self.editor.applied.billboards.count as usize;
        if let Some(sphere) = self
            .selection
            .selected
            .and_then(|i| spheres.get(random + i))
        {
            if let (Some(center), Some(edge)) = (
                to_screen(sphere.center),
                to_screen(sphere.center + right * sphere.radius),
            ) {
                painter.circle_stroke(
                    center,
                    center.distance(edge),
                    Stroke::new(2.0, Color32::YELLOW),
                );
            }
        }
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        if self.options.lose_device_after == Some(self.frames) {
            // Fault injection for tests: the same path a driver reset or a removed GPU takes.
            self.render_state.device.destroy();
        }
        if let Some(reason) = self.device_lost.lock().ok().and_then(|lost| lost.clone()) {
            if !self.exit_requested {
                self.exit_requested = true;
                log_error(&format!(
                    "cumulo: the GPU device was lost ({reason}); closing the viewer."
                ));
                self.platform.device_lost(&reason);
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let dt = ctx.input(|i| i.stable_dt);
        self.frame_seconds.push_back(dt);
        if self.frame_seconds.len() > 60 {
            self.frame_seconds.pop_front();
        }
        self.clock.advance(dt.min(0.1));
        let day = &mut self.editor.draft.daylight;
        if day.enabled && day.from_calendar && self.day_hours_per_second > 0.0 {
            day.hour = (day.hour + self.day_hours_per_second * dt.min(0.1)).rem_euclid(24.0);
        }
        self.tell_gpu_errors();
        self.handle_keys(&ctx);
        self.finish_screenshot(&ctx);
        self.finish_readbacks();
        self.take_settings_file();
        self.take_sphere_list();
        self.take_vdb_file();
        self.take_weather_file();
        egui::Panel::top("top bar").show(ui, |ui| self.top_bar(ui, frame));
        egui::Panel::left("settings")
            .resizable(true)
            .default_size(330.0)
            .show(ui, |ui| self.side_panel(ui));
        self.apply_settings();
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.central_view(ui));
        self.frames += 1;
        if let (2, Some((width, height))) = (self.frames, self.options.resize_to) {
            ctx.send_viewport_cmd(egui::ViewportCommand::InnerSize(Vec2::new(
                width as f32,
                height as f32,
            )));
        }
        if let Some(limit) = self.options.exit_after_frames {
            if self.frames == limit && !self.exit_requested {
                self.exit_requested = true;
                match self.options.screenshot.clone() {
                    Some(name) => self.request_screenshot(&ctx, true, Some(name)),
                    None => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
                }
            }
        }
        ctx.request_repaint();
    }
}

/// An error for whoever runs the viewer: the terminal natively, the console in the browser
/// (eframe's web logger), where standard error goes nowhere.
fn log_error(message: &str) {
    #[cfg(target_arch = "wasm32")]
    log::error!("{message}");
    #[cfg(not(target_arch = "wasm32"))]
    eprintln!("{message}");
}
