//! One control per field of `Settings`, grouped like the paper's UI (Sun, Volume, Billboards,
//! Cone trace, Noise, Debug), and the World (terrain, shadow map). Each writes the editor's draft; the app applies it every frame.

use cumulo::settings::{Billboard, MAX_PHOTONS, MIN_PHOTONS};
use eframe::egui::{self, DragValue, Slider, Ui};

use crate::editor::SettingsEditor;

fn vec3(ui: &mut Ui, label: &str, value: &mut [f32; 3], speed: f64, range: (f32, f32)) {
    ui.horizontal(|ui| {
        ui.label(label);
        for component in value.iter_mut() {
            ui.add(
                DragValue::new(component)
                    .speed(speed)
                    .range(range.0..=range.1),
            );
        }
    });
}

/// The paper's colors are stored as they are shown (not linear), like egui's sRGB bytes.
fn color(ui: &mut Ui, label: &str, value: &mut [f32; 3]) {
    ui.horizontal(|ui| {
        let mut bytes = value.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
        if ui.color_edit_button_srgb(&mut bytes).changed() {
            *value = bytes.map(|b| f32::from(b) / 255.0);
        }
        ui.label(label);
    });
}

/// Sun: position (or azimuth/elevation), disc colors and radii.
pub fn sun(ui: &mut Ui, editor: &mut SettingsEditor) {
    let by_daylight = editor.draft.daylight.enabled;
    if by_daylight {
        ui.label("The time of day places and colours the sun (Time of day panel).");
    }
    ui.add_enabled_ui(!by_daylight, |ui| sun_controls(ui, editor));
}

fn sun_controls(ui: &mut Ui, editor: &mut SettingsEditor) {
    let (mut azimuth, mut elevation) = editor.sun_azimuth_elevation();
    let azimuth_changed = ui
        .add(Slider::new(&mut azimuth, -180.0..=180.0).text("azimuth °"))
        .changed();
    let elevation_changed = ui
        .add(Slider::new(&mut elevation, -89.0..=90.0).text("elevation °"))
        .changed();
    if azimuth_changed || elevation_changed {
        editor.set_sun_azimuth_elevation(azimuth, elevation);
    }
    let sun = &mut editor.draft.sun;
    vec3(ui, "position", &mut sun.position, 0.1, (-100.0, 100.0));
    color(ui, "inner color", &mut sun.inner_color);
    color(ui, "outer color", &mut sun.outer_color);
    ui.add(Slider::new(&mut sun.inner_radius, 0.0..=10.0).text("inner radius"));
    ui.add(Slider::new(&mut sun.outer_radius, 0.0..=10.0).text("outer radius"));
    ui.checkbox(&mut sun.visible, "draw the disc");
    color(ui, "sky color", &mut editor.draft.sky.color);
}

/// Volume: position, bounds, scale, fluffiness, resolutions, and the cloud's shape (`[shape]`).
pub fn volume(ui: &mut Ui, editor: &mut SettingsEditor) {
    let volume = &mut editor.draft.volume;
    vec3(ui, "position", &mut volume.position, 0.1, (-1000.0, 1000.0));
    vec3(
        ui,
        "bounds min",
        &mut volume.bounds_min,
        0.05,
        (-20.0, -0.1),
    );
    vec3(ui, "bounds max", &mut volume.bounds_max, 0.05, (0.1, 20.0));
    let mut scale = volume.bounds_max[0];
    if ui
        .add(Slider::new(&mut scale, 0.1..=20.0).text("scale (all bounds ±s)"))
        .changed()
    {
        volume.bounds_min = [-scale; 3];
        volume.bounds_max = [scale; 3];
    }
    ui.add(Slider::new(&mut volume.fluffiness, 0.01..=2.0).text("fluffiness"));
    power_of_two(
        ui,
        "resolution",
        &mut volume.resolution,
        &[8, 16, 32, 64, 128, 256],
    );
    ui.add(
        Slider::new(&mut volume.light_map_resolution, 16..=2048)
            .logarithmic(true)
            .text("light map"),
    );
    let shape = &mut editor.draft.shape;
    ui.add(Slider::new(&mut shape.base, 0.0..=0.9).text("flat base (share of the box)"))
        .on_hover_text("Nothing of the cloud below this height: a flat base (0: none).");
    ui.add(Slider::new(&mut shape.base_erosion, 0.0..=1.0).text("erosion at the base"))
        .on_hover_text(
            "Physical lighting: the erosion at the base as a share of the top's (1: even).",
        );
}

fn power_of_two(ui: &mut Ui, label: &str, value: &mut u32, choices: &[u32]) {
    egui::ComboBox::from_label(label)
        .selected_text(format!("{value}³"))
        .show_ui(ui, |ui| {
            for choice in choices {
                ui.selectable_value(value, *choice, format!("{choice}³"));
            }
        });
}

/// What the billboards panel asks of the app besides editing the draft.
#[derive(Default)]
pub struct BillboardSelection {
    /// The selected hand-placed billboard, highlighted in the view.
    pub selected: Option<usize>,
}

/// Billboards: random generation, and the list of hand-placed ones to select and edit.
pub fn billboards(ui: &mut Ui, editor: &mut SettingsEditor, selection: &mut BillboardSelection) {
    let boards = &mut editor.draft.billboards;
    ui.horizontal(|ui| {
        ui.label("seed");
        ui.add(DragValue::new(&mut boards.seed));
        ui.label("count");
        ui.add(DragValue::new(&mut boards.count).range(0..=cumulo::settings::MAX_BILLBOARDS));
    });
    vec3(
        ui,
        "offset min",
        &mut boards.offset_min,
        0.05,
        (-100.0, 100.0),
    );
    vec3(
        ui,
        "offset max",
        &mut boards.offset_max,
        0.05,
        (-100.0, 100.0),
    );
    ui.add(Slider::new(&mut boards.radius_min, 0.1..=10.0).text("radius min"));
    ui.add(Slider::new(&mut boards.radius_max, 0.1..=10.0).text("radius max"));
    ui.horizontal(|ui| {
        if ui
            .button("Regenerate")
            .on_hover_text("replace the cloud with `count` random billboards from `seed`")
            .clicked()
        {
            let (seed, count) = (editor.draft.billboards.seed, editor.draft.billboards.count);
            editor.regenerate(seed, count);
            selection.selected = None;
        }
        if ui
            .button("Make editable")
            .on_hover_text("turn the random billboards into hand-placed ones")
            .clicked()
        {
            editor.bake_billboards();
        }
        if ui.button("Add").clicked() {
            selection.selected = Some(editor.add_billboard());
        }
        if let Some(index) = selection.selected {
            if ui.button("Delete selected").clicked() {
                editor.delete_billboard(index);
                selection.selected = None;
            }
        }
    });
    let extra = &mut editor.draft.billboards.extra;
    if selection.selected.is_some_and(|i| i >= extra.len()) {
        selection.selected = None;
    }
    if let Some(index) = selection.selected {
        let board: &mut Billboard = &mut extra[index];
        ui.label(format!("selected: hand-placed #{index}"));
        vec3(ui, "offset", &mut board.offset, 0.05, (-100.0, 100.0));
        ui.add(Slider::new(&mut board.radius, 0.1..=10.0).text("radius"));
        ui.add(Slider::new(&mut board.density, 0.01..=1.0).text("density"));
    }
    ui.label(format!("{} hand-placed:", extra.len()));
    egui::ScrollArea::vertical()
        .id_salt("billboard list")
        .max_height(140.0)
        .show(ui, |ui| {
            for (index, board) in extra.iter().enumerate() {
                let mut text = format!(
                    "#{index}  ({:.1}, {:.1}, {:.1})  r {:.2}",
                    board.offset[0], board.offset[1], board.offset[2], board.radius
                );
                if board.density != 1.0 {
                    text.push_str(&format!("  d {:.2}", board.density));
                }
                if ui
                    .selectable_label(selection.selected == Some(index), text)
                    .clicked()
                {
                    selection.selected = Some(index);
                }
            }
        });
}

/// Cone trace (VXGI): on/off, steps, angle, initial height, LOD offset, down scaling.
pub fn cone_trace(ui: &mut Ui, editor: &mut SettingsEditor) {
    let cone = &mut editor.draft.cone_trace;
    ui.checkbox(&mut cone.enabled, "cone trace");
    ui.add(Slider::new(&mut cone.steps, 1..=64).text("steps"));
    ui.add(Slider::new(&mut cone.angle, 0.0..=3.1).text("angle (rad)"));
    ui.add(Slider::new(&mut cone.initial_height, 0.0..=1.0).text("initial height"));
    ui.add(Slider::new(&mut cone.lod_offset, 0.0..=5.0).text("LOD offset"));
    ui.add(Slider::new(&mut cone.down_scaling, 0.01..=10.0).text("down scaling"));
}

/// Noise: on/off, march, octaves, wind, colors.
pub fn noise(ui: &mut Ui, editor: &mut SettingsEditor) {
    let noise = &mut editor.draft.noise;
    ui.checkbox(&mut noise.enabled, "noise fog");
    ui.horizontal(|ui| {
        ui.label("seed");
        ui.add(DragValue::new(&mut noise.seed));
    });
    power_of_two(
        ui,
        "noise resolution",
        &mut noise.resolution,
        &[8, 16, 32, 64, 128],
    );
    ui.add(
        Slider::new(&mut noise.step_size, 0.001..=1.0)
            .logarithmic(true)
            .text("step size"),
    );
    ui.add(Slider::new(&mut noise.opacity, 0.1..=40.0).text("opacity"));
    ui.add(Slider::new(&mut noise.octaves, 1..=cumulo::settings::MAX_OCTAVES).text("octaves"));
    ui.add(Slider::new(&mut noise.frequency, 0.01..=10.0).text("frequency"));
    ui.add(Slider::new(&mut noise.persistence, 0.01..=1.0).text("persistence"));
    vec3(ui, "wind", &mut noise.wind, 0.001, (-1.0, 1.0));
    ui.add(Slider::new(&mut noise.wind_octave_factor, 0.0..=4.0).text("wind per octave ×"));
    ui.add(
        Slider::new(&mut noise.scale, 0.1..=1000.0)
            .logarithmic(true)
            .text("noise scale"),
    );
    ui.add(Slider::new(&mut noise.min_steps, 2..=64).text("min steps"));
    ui.add(Slider::new(&mut noise.max_steps, 2..=64).text("max steps"));
    ui.add(Slider::new(&mut noise.min_color, 0.0..=1.0).text("min color"));
    ui.add(Slider::new(&mut noise.color_scale, 0.0..=1.0).text("color scale"));
}

/// Lighting: the paper's shading or the physical one, and every knob of the physical one
/// (docs/PHYSICAL.md). Radiances are linear and may exceed 1, so they are numbers, not colors.
pub fn lighting(ui: &mut Ui, editor: &mut SettingsEditor) {
    use cumulo::{Lighting, MultipleScattering, ToneMap};
    let draft = &mut editor.draft;
    ui.horizontal(|ui| {
        ui.selectable_value(&mut draft.lighting, Lighting::Paper, "paper");
        ui.selectable_value(&mut draft.lighting, Lighting::Physical, "physical");
    });
    if draft.lighting != Lighting::Physical {
        ui.label("The paper's shading: Cone trace and Noise.");
        return;
    }
    let p = &mut draft.physical;
    ui.add(
        Slider::new(&mut p.extinction, 0.01..=100.0)
            .logarithmic(true)
            .text("extinction σt / unit"),
    );
    ui.add(Slider::new(&mut p.albedo, 0.0..=1.0).text("albedo"));
    ui.add(Slider::new(&mut p.erosion, 0.0..=1.0).text("noise erosion"));
    ui.add(Slider::new(&mut p.detail, 0.0..=1.0).text("detail erosion"));
    ui.add(
        Slider::new(&mut p.detail_scale, 0.5..=100.0)
            .logarithmic(true)
            .text("detail scale"),
    );
    ui.add(Slider::new(&mut p.body_lod, 0.0..=4.0).text("body mip level"));
    power_of_two(
        ui,
        "grid points per axis",
        &mut p.density_resolution,
        &[16, 32, 64, 128, 256],
    );
    ui.add(
        Slider::new(&mut p.view_steps, 8..=2048)
            .logarithmic(true)
            .text("view steps"),
    )
    .on_hover_text(
        "Steps of the view march across the volume's diagonal; at most two per grid cell \
         (a 32³ grid: 111), finer ones add time, not detail.",
    );
    ui.add(
        Slider::new(&mut p.sun_steps, 4..=1024)
            .logarithmic(true)
            .text("sun steps"),
    );
    ui.add(Slider::new(&mut p.forward_g, 0.0..=0.99).text("forward g"));
    ui.add(Slider::new(&mut p.back_g, -0.99..=0.0).text("backward g"));
    ui.add(Slider::new(&mut p.forward_weight, 0.0..=1.0).text("forward weight"));
    ui.horizontal(|ui| {
        ui.label("multiple scattering");
        ui.selectable_value(
            &mut p.multiple,
            MultipleScattering::Octaves,
            "octaves (fitted)",
        )
        .on_hover_text("Wrenninge's octaves, their weights fitted on path-traced scenes.");
        ui.selectable_value(
            &mut p.multiple,
            MultipleScattering::Photons,
            "photons (computed)",
        )
        .on_hover_text(
            "Photons from the sun and the sky traced through the cloud each time its \
                 lighting is made: docs/PHYSICAL.md.",
        );
    });
    if p.multiple == MultipleScattering::Photons {
        ui.add(
            Slider::new(&mut p.photons, MIN_PHOTONS..=MAX_PHOTONS)
                .logarithmic(true)
                .text("photons"),
        );
        ui.add(Slider::new(&mut p.photon_frames, 1..=64).text("frames per estimate"))
            .on_hover_text(
                "A moving cloud traces photons / frames each frame and blends them into \
                 the estimate it keeps.",
            );
    }
    ui.add(Slider::new(&mut p.scattering_octaves, 1..=8).text("scattering orders"));
    ui.add(Slider::new(&mut p.octave_extinction, 0.0..=1.0).text("order extinction a"));
    ui.add(Slider::new(&mut p.octave_contribution, 0.0..=1.0).text("order contribution b"));
    ui.add(Slider::new(&mut p.octave_eccentricity, 0.0..=1.0).text("order eccentricity c"));
    ui.add(Slider::new(&mut p.multiple_tail, 0.0..=4.0).text("orders beyond (tail)"));
    ui.add(Slider::new(&mut p.powder, 0.0..=1.0).text("powder"));
    vec3(
        ui,
        "sun irradiance",
        &mut p.sun_irradiance,
        0.05,
        (0.0, 1000.0),
    );
    vec3(ui, "sky top", &mut p.sky_top, 0.01, (0.0, 1000.0));
    vec3(ui, "sky bottom", &mut p.sky_bottom, 0.01, (0.0, 1000.0));
    ui.add(
        Slider::new(&mut p.exposure, 0.01..=100.0)
            .logarithmic(true)
            .text("exposure"),
    );
    ui.horizontal(|ui| {
        ui.label("tone map");
        ui.selectable_value(&mut p.tone_map, ToneMap::Aces, "ACES");
        ui.selectable_value(&mut p.tone_map, ToneMap::None, "none");
    });
}

/// World: the demo terrain (`[terrain]`) and the cloud's shadow map (`[shadows]`).
/// The time of day (`[daylight]`): the sun from its angles or the calendar, the air's haze.
/// With `play_hours_per_second` above 0 the day runs by itself (the hour advances and wraps).
pub fn daylight(ui: &mut Ui, editor: &mut SettingsEditor, play_hours_per_second: &mut f32) {
    let day = &mut editor.draft.daylight;
    ui.checkbox(&mut day.enabled, "sun and sky from the time of day");
    ui.add_enabled_ui(day.enabled, |ui| {
        ui.horizontal(|ui| {
            ui.selectable_value(&mut day.from_calendar, false, "angles");
            ui.selectable_value(&mut day.from_calendar, true, "calendar");
        });
        if day.from_calendar {
            ui.add(Slider::new(&mut day.hour, 0.0..=24.0).text("hour (solar time)"));
            ui.add(Slider::new(&mut day.day_of_year, 1..=366).text("day of the year"));
            ui.add(Slider::new(&mut day.latitude_degrees, -90.0..=90.0).text("latitude °N"));
            ui.add(
                Slider::new(play_hours_per_second, 0.0..=2.0).text("play the day (hours per s)"),
            );
        } else {
            ui.add(Slider::new(&mut day.azimuth_degrees, 0.0..=360.0).text("sun azimuth °"));
            ui.add(Slider::new(&mut day.elevation_degrees, -90.0..=90.0).text("sun elevation °"));
        }
        ui.add(Slider::new(&mut day.turbidity, 1.7..=10.0).text("turbidity (haze)"));
        ui.add(Slider::new(&mut day.sun_distance, 1.0..=1000.0).text("sun distance"));
        ui.checkbox(&mut day.auto_exposure, "adapt the exposure to the light");
    });
    let playing = day.enabled && day.from_calendar && *play_hours_per_second > 0.0;
    atmosphere(ui, editor);
    if playing {
        ui.ctx().request_repaint();
    }
}

/// The atmosphere (`[atmosphere]`, docs/SKY.md): the sky per pixel from the air, which also
/// colours the sun at the clouds and lights their ambient.
fn atmosphere(ui: &mut Ui, editor: &mut SettingsEditor) {
    let air = &mut editor.draft.atmosphere;
    ui.separator();
    ui.checkbox(&mut air.enabled, "the sky from the atmosphere (per pixel)");
    ui.add_enabled_ui(air.enabled, |ui| {
        ui.add(
            Slider::new(&mut air.mie_scattering, 0.0..=0.1)
                .logarithmic(true)
                .text("aerosols: Mie scattering (per km)"),
        );
        ui.add(Slider::new(&mut air.mie_asymmetry, 0.0..=0.99).text("aerosols: asymmetry g"));
        ui.add(
            Slider::new(&mut air.rayleigh_scale_height_km, 0.1..=100.0)
                .logarithmic(true)
                .text("Rayleigh scale height (km)"),
        );
        let mut albedo = air.ground_albedo[0];
        if ui
            .add(Slider::new(&mut albedo, 0.0..=1.0).text("ground albedo"))
            .changed()
        {
            air.ground_albedo = [albedo; 3];
        }
        ui.add(
            Slider::new(&mut air.meters_per_unit, 0.001..=100_000.0)
                .logarithmic(true)
                .text("metres per world unit"),
        );
        ui.add(Slider::new(&mut air.ground_height, -1000.0..=1000.0).text("ground's height (y)"));
        ui.add(Slider::new(&mut air.limb_darkening, 0.0..=1.0).text("the sun's limb darkening"));
        ui.checkbox(
            &mut air.aerial_perspective,
            "aerial perspective (the clouds seen through the air)",
        );
        ui.checkbox(
            &mut air.light_shafts,
            "light shafts (the clouds' shadows in the air; needs shadows)",
        );
        ui.add_enabled(
            air.light_shafts,
            Slider::new(&mut air.shaft_pixels, 2..=64).text("light shafts: pixels per column"),
        );
    });
}

/// The sky (`[field]`): a cloudscape of many clouds instead of the one cloud: its coverage,
/// the mix of cloud types, the wind, the clouds' lives, the area and how it is drawn.
pub fn sky(ui: &mut Ui, editor: &mut SettingsEditor) {
    let field = &mut editor.draft.field;
    ui.checkbox(
        &mut field.enabled,
        "a sky of many clouds (instead of the one cloud)",
    );
    ui.add_enabled_ui(field.enabled, |ui| {
        ui.add(Slider::new(&mut field.coverage, 0.0..=1.0).text("coverage (0 clear, 1 overcast)"));
        ui.label("mix of cloud types:");
        ui.add(Slider::new(&mut field.mix[0], 0.0..=1.0).text("cumulus"));
        ui.add(Slider::new(&mut field.mix[1], 0.0..=1.0).text("stratocumulus"));
        ui.add(Slider::new(&mut field.mix[2], 0.0..=1.0).text("towering cumulus"));
        if field.mix.iter().sum::<f32>() <= 0.0 {
            field.mix[0] = 0.01;
        }
        ui.add(Slider::new(&mut field.wind[0], -2.0..=2.0).text("wind x (units/s)"));
        ui.add(Slider::new(&mut field.wind[1], -2.0..=2.0).text("wind z (units/s)"));
        ui.add(
            Slider::new(&mut field.lifetime, 10.0..=7200.0)
                .logarithmic(true)
                .text("a cloud's life (s)"),
        );
        ui.horizontal(|ui| {
            ui.label("seed");
            ui.add(DragValue::new(&mut field.seed));
        });
        ui.add(Slider::new(&mut field.altitude, -100.0..=200.0).text("cloud base altitude"));
        ui.add(
            Slider::new(&mut field.area, 20.0..=2000.0)
                .logarithmic(true)
                .text("area (side)"),
        );
        let min_cell = (field.area / 300.0).max(1.0);
        ui.add(
            Slider::new(&mut field.cell, min_cell..=40.0_f32.max(min_cell))
                .text("cell (a cloud's spacing)"),
        );
        ui.add(Slider::new(&mut field.billboards, 4..=512).text("billboards per cloud"));
        ui.add(
            Slider::new(
                &mut field.max_visible,
                1..=cumulo::field::MAX_VISIBLE_CLOUDS,
            )
            .text("most clouds drawn"),
        );
        ui.checkbox(
            &mut field.lod,
            "fewer billboards and coarser volumes far away",
        );
        ui.add_enabled(
            field.lod,
            Slider::new(&mut field.lod_voxel_pixels, 0.1..=8.0)
                .logarithmic(true)
                .text("level change at voxel width (px)"),
        );
        ui.checkbox(
            &mut field.shade_each_other,
            "clouds shade each other (the sun's light through the clouds before it)",
        );
        ui.checkbox(
            &mut field.light_each_other,
            "clouds light each other (physical lighting: the light one scatters onto another)",
        );
        ui.add(
            Slider::new(&mut field.shadow_resolution, 16..=4096)
                .logarithmic(true)
                .text("sky shadow map (texels a side)"),
        );
        ui.label("Play the clock (top bar) with a high speed to watch clouds form and drift.");
    });
}

pub fn world(ui: &mut Ui, editor: &mut SettingsEditor) {
    let terrain = &mut editor.draft.terrain;
    ui.checkbox(&mut terrain.enabled, "terrain (the demo valley)");
    ui.add_enabled_ui(terrain.enabled, |ui| {
        vec3(
            ui,
            "center (x, floor y, z)",
            &mut terrain.center,
            0.5,
            (-10000.0, 10000.0),
        );
        ui.add(Slider::new(&mut terrain.size, 1.0..=1000.0).text("size"));
        ui.add(Slider::new(&mut terrain.height, 0.0..=200.0).text("hill height"));
        ui.add(Slider::new(&mut terrain.valley_width, 0.0..=1.0).text("valley floor share"));
        ui.add(Slider::new(&mut terrain.resolution, 2..=512).text("vertices per side"));
        ui.horizontal(|ui| {
            ui.label("seed");
            ui.add(DragValue::new(&mut terrain.seed));
        });
        color(ui, "valley floor color", &mut terrain.low_color);
        color(ui, "hilltop color", &mut terrain.high_color);
    });
    ui.separator();
    let shadows = &mut editor.draft.shadows;
    ui.checkbox(&mut shadows.enabled, "cloud shadow map");
    ui.add_enabled_ui(shadows.enabled, |ui| {
        ui.add(Slider::new(&mut shadows.resolution, 8..=1024).text("texels per side"));
        ui.add(Slider::new(&mut shadows.steps, 4..=256).text("steps per column"));
        ui.add(
            Slider::new(&mut shadows.paper_extinction, 0.0..=20.0)
                .text("paper lighting's extinction"),
        );
    });
}
