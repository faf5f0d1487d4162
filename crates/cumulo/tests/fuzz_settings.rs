//! Property tests: random TOML, random settings and random small frames must never panic or
//! raise a wgpu validation error; bad input is an error that names what is wrong.

mod common;

use common::{assert_no_wgpu_errors, gpu, render};
use cumulo::{presets, Renderer, Settings};
use proptest::prelude::*;

/// Numbers that break naive code: NaN, infinities, zero, negatives, huge, tiny.
fn nasty_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(-1.0),
        Just(1e30),
        Just(-1e30),
        Just(1e-30),
        -1000.0f32..1000.0,
        0.0f32..1.0,
    ]
}

fn nasty_u32() -> impl Strategy<Value = u32> {
    prop_oneof![
        Just(0u32),
        Just(1),
        Just(u32::MAX),
        0u32..300,
        Just(48),
        Just(4096)
    ]
}

/// A text edit of a valid preset: a line dropped, doubled, or a value replaced.
fn mutated_preset() -> impl Strategy<Value = String> {
    (
        0..presets::NAMES.len(),
        any::<u16>(),
        0u8..4,
        "[a-z_=.\\[\\]0-9\"-]{0,12}",
    )
        .prop_map(|(preset, at, kind, junk)| {
            let text = presets::preset_text(presets::NAMES[preset]).unwrap_or("");
            let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
            if lines.is_empty() {
                return junk;
            }
            let i = usize::from(at) % lines.len();
            match kind {
                0 => {
                    lines.remove(i);
                }
                1 => lines.insert(i, lines[i].clone()),
                2 => {
                    if let Some((key, _)) = lines[i].clone().split_once('=') {
                        lines[i] = format!("{key}= {junk}");
                    }
                }
                _ => lines.insert(i, junk),
            }
            lines.join("\n")
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, .. ProptestConfig::default() })]

    /// Any text: parsing returns settings or an error, never a panic; errors say where.
    #[test]
    fn any_toml_text_parses_or_is_refused(text in prop_oneof!["\\PC{0,200}", mutated_preset()]) {
        match Settings::from_toml_str(&text) {
            Ok(settings) => prop_assert!(settings.validate().is_ok()),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

/// The fields `any_numbers_validate_or_name_the_field` sets, each by the key a range error
/// names it with and the value it would show: a vector's components with their axis, and the
/// whole vector where a check relates it to another point.
fn fuzzed_fields(s: &Settings) -> Vec<(String, String)> {
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut vector = |key: &str, v: [f32; 3]| {
        for (axis, component) in ["x", "y", "z"].iter().zip(v) {
            fields.push((format!("{key}.{axis}"), component.to_string()));
        }
        fields.push((key.to_string(), format!("{v:?}")));
    };
    vector("sun.position", s.sun.position);
    vector("volume.bounds_min", s.volume.bounds_min);
    vector("volume.bounds_max", s.volume.bounds_max);
    vector("billboards.offset_min", s.billboards.offset_min);
    vector("noise.wind", s.noise.wind);
    for (axis, component) in ["x", "z"].iter().zip(s.field.wind) {
        fields.push((format!("field.wind.{axis}"), component.to_string()));
    }
    fields.push(("field.wind".into(), format!("{:?}", s.field.wind)));
    let scalars: [(&str, f32); 20] = [
        ("sun.inner_radius", s.sun.inner_radius),
        ("sun.outer_radius", s.sun.outer_radius),
        ("volume.fluffiness", s.volume.fluffiness),
        ("billboards.radius_min", s.billboards.radius_min),
        ("billboards.radius_max", s.billboards.radius_max),
        ("cone_trace.angle", s.cone_trace.angle),
        ("cone_trace.initial_height", s.cone_trace.initial_height),
        ("cone_trace.down_scaling", s.cone_trace.down_scaling),
        ("noise.step_size", s.noise.step_size),
        ("noise.opacity", s.noise.opacity),
        ("noise.frequency", s.noise.frequency),
        ("noise.persistence", s.noise.persistence),
        ("noise.scale", s.noise.scale),
        ("camera.fov_y_degrees", s.camera.fov_y_degrees),
        ("camera.near", s.camera.near),
        ("camera.far", s.camera.far),
        ("field.coverage", s.field.coverage),
        ("field.area", s.field.area),
        ("field.cell", s.field.cell),
        ("field.lod_voxel_pixels", s.field.lod_voxel_pixels),
    ];
    let counts: [(&str, u32); 10] = [
        ("volume.resolution", s.volume.resolution),
        ("volume.light_map_resolution", s.volume.light_map_resolution),
        ("billboards.count", s.billboards.count),
        ("cone_trace.steps", s.cone_trace.steps),
        ("noise.octaves", s.noise.octaves),
        ("noise.min_steps", s.noise.min_steps),
        ("noise.max_steps", s.noise.max_steps),
        ("noise.resolution", s.noise.resolution),
        ("field.max_visible", s.field.max_visible),
        ("field.billboards", s.field.billboards),
    ];
    fields.extend(scalars.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    fields.extend(counts.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    fields
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, failure_persistence: None, .. ProptestConfig::default() })]

    /// Any numbers in any field: validation accepts or names the field, never panics.
    #[test]
    fn any_numbers_validate_or_name_the_field(
        floats in proptest::collection::vec(nasty_f32(), 29),
        counts in proptest::collection::vec(nasty_u32(), 10),
    ) {
        let mut s = Settings::default();
        s.sun.position = [floats[0], floats[1], floats[2]];
        s.sun.inner_radius = floats[3];
        s.sun.outer_radius = floats[4];
        s.volume.bounds_min[0] = floats[5];
        s.volume.bounds_max[1] = floats[6];
        s.volume.fluffiness = floats[7];
        s.billboards.offset_min[2] = floats[8];
        s.billboards.radius_min = floats[9];
        s.billboards.radius_max = floats[10];
        s.cone_trace.angle = floats[11];
        s.cone_trace.initial_height = floats[12];
        s.cone_trace.down_scaling = floats[13];
        s.noise.step_size = floats[14];
        s.noise.opacity = floats[15];
        s.noise.frequency = floats[16];
        s.noise.persistence = floats[17];
        s.noise.wind = [floats[18], 0.0, floats[19]];
        s.noise.scale = floats[20];
        s.camera.fov_y_degrees = floats[21];
        s.camera.near = floats[22];
        s.camera.far = floats[23];
        s.volume.resolution = counts[0];
        s.volume.light_map_resolution = counts[1];
        s.billboards.count = counts[2];
        s.cone_trace.steps = counts[3];
        s.noise.octaves = counts[4];
        s.noise.min_steps = counts[5];
        s.noise.max_steps = counts[6];
        s.noise.resolution = counts[7];
        s.field.coverage = floats[24];
        s.field.area = floats[25];
        s.field.cell = floats[26];
        s.field.wind[1] = floats[27];
        s.field.lod_voxel_pixels = floats[28];
        s.field.max_visible = counts[8];
        s.field.billboards = counts[9];
        match s.validate() {
            Err(e) => {
                let message = e.to_string();
                prop_assert!(message.contains(" = ") && message.contains("allowed"), "{}", message);
                // The error names a field this case set, with the value it holds.
                let cumulo::SettingsError::OutOfRange { key, value, .. } = &e else {
                    return Err(TestCaseError::fail(format!("not a range error: {message}")));
                };
                let fields = fuzzed_fields(&s);
                prop_assert!(
                    fields.iter().any(|(k, v)| k == key && v == value),
                    "{message}: names no field the case set to that value ({fields:?})"
                );
            }
            Ok(()) => {
                // Whatever passes is finite and in range.
                prop_assert!(floats.iter().all(|f| f.is_finite()), "a non-finite value passed: {:?}", floats);
                prop_assert!(s.volume.resolution.is_power_of_two() && s.billboards.count <= 100_000);
            }
        }
    }
}

/// Settings small enough to render quickly on a software rasterizer, from random choices,
/// some of them out of range.
fn small_settings() -> impl Strategy<Value = Settings> {
    (
        (
            0usize..presets::NAMES.len(),
            0u32..60,
            prop_oneof![Just(8u32), Just(16), Just(32), Just(12)],
        ),
        (
            prop_oneof![Just(16u32), Just(48), Just(64), Just(8)],
            1u32..40,
            1u32..11,
        ),
        (-60.0f32..60.0, -60.0f32..60.0, -60.0f32..60.0),
        (
            0.0f32..3.2,
            0.0f32..1.2,
            0.0f32..5.5,
            any::<bool>(),
            any::<bool>(),
        ),
        (
            0.1f32..12.0,
            0.005f32..2.2,
            -0.2f32..0.2,
            prop_oneof![Just(1u32), Just(4), Just(16), Just(2), 0u32..20],
            prop_oneof![Just(1.0f32), Just(0.5), Just(0.25), 0.1f32..1.2],
        ),
    )
        .prop_map(|(a, b, sun, cone, fluff)| {
            let (preset, count, resolution) = a;
            let (light_map, steps, octaves) = b;
            let mut s = presets::preset(presets::NAMES[preset]).unwrap_or_default();
            s.billboards.count = count;
            s.volume.resolution = resolution;
            s.volume.light_map_resolution = light_map;
            s.cone_trace.steps = steps;
            s.noise.octaves = octaves;
            s.sun.position = [sun.0, sun.1, sun.2];
            s.cone_trace.angle = cone.0;
            s.cone_trace.initial_height = cone.1;
            s.cone_trace.lod_offset = cone.2;
            s.cone_trace.enabled = cone.3;
            s.noise.enabled = cone.4;
            s.billboards.radius_max = fluff.0.max(s.billboards.radius_min);
            s.volume.fluffiness = fluff.1;
            s.noise.wind = [fluff.2, 0.0, -fluff.2];
            s.performance.temporal_phases = fluff.3;
            s.performance.render_scale = fluff.4;
            // A sky preset's cloudscape: a few clouds at most, out of range now and then
            // (no clouds drawn, a coverage outside [0, 1]).
            s.field.max_visible = count % 8;
            s.field.coverage = 0.5 + fluff.2 * 2.75;
            // Physical presets: either model of the orders above the first, the photons (the
            // default) at their fewest, so that each case's new estimate costs little.
            if count % 3 == 0 {
                s.physical.multiple = cumulo::MultipleScattering::Octaves;
            }
            s.physical.photons = cumulo::settings::MIN_PHOTONS;
            s
        })
}

/// Random small scenes, each set on one live renderer and drawn as one 16x16 frame: valid ones
/// render without a wgpu error, invalid ones are refused and the renderer keeps working.
#[test]
fn random_small_frames_render_or_are_refused() {
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let first = Settings::default();
    // The runner takes an `Fn`: the renderer and the counts live in cells.
    let renderer = std::cell::RefCell::new(
        Renderer::new(&gpu.device, &gpu.queue, format, &first).expect("renderer"),
    );
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 1000,
        failure_persistence: None,
        ..ProptestConfig::default()
    });
    let (rendered, refused) = (std::cell::Cell::new(0u32), std::cell::Cell::new(0u32));
    runner
        .run(&small_settings(), |settings| {
            let mut renderer = renderer.borrow_mut();
            match renderer.set_settings(&gpu.device, &gpu.queue, &settings) {
                Ok(()) => {
                    let pixels = render(&gpu, &mut renderer, &settings, 16, 16, 1.5);
                    prop_assert_eq!(pixels.len(), 16 * 16 * 4);
                    rendered.set(rendered.get() + 1);
                }
                Err(e) => {
                    prop_assert!(settings.validate().is_err() || e.to_string().contains("max_"));
                    refused.set(refused.get() + 1);
                }
            }
            let errors = gpu.take_errors();
            prop_assert!(errors.is_empty(), "wgpu errors: {:?}", errors);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
    let (rendered, refused) = (rendered.get(), refused.get());
    eprintln!("random frames: {rendered} rendered, {refused} refused");
    assert!(
        rendered > 100 && refused > 10,
        "{rendered} rendered, {refused} refused"
    );
    assert_no_wgpu_errors(&gpu);
}

/// The fields `one_bad_field_is_named` sets one at a time: the key a range error names it by,
/// the field a check relates it to (the error may name either), and how to set it.
type FloatField = (&'static str, &'static str, fn(&mut Settings, f32));
const FLOAT_FIELDS: [FloatField; 16] = [
    ("sun.inner_radius", "sun.outer_radius", |s, v| {
        s.sun.inner_radius = v
    }),
    ("sun.outer_radius", "sun.inner_radius", |s, v| {
        s.sun.outer_radius = v
    }),
    ("volume.fluffiness", "", |s, v| s.volume.fluffiness = v),
    ("billboards.radius_min", "billboards.radius_max", |s, v| {
        s.billboards.radius_min = v
    }),
    ("billboards.radius_max", "billboards.radius_min", |s, v| {
        s.billboards.radius_max = v
    }),
    ("cone_trace.angle", "", |s, v| s.cone_trace.angle = v),
    ("cone_trace.initial_height", "", |s, v| {
        s.cone_trace.initial_height = v
    }),
    ("noise.step_size", "", |s, v| s.noise.step_size = v),
    ("noise.opacity", "", |s, v| s.noise.opacity = v),
    ("noise.frequency", "", |s, v| s.noise.frequency = v),
    ("noise.persistence", "", |s, v| s.noise.persistence = v),
    ("noise.scale", "", |s, v| s.noise.scale = v),
    ("camera.fov_y_degrees", "", |s, v| {
        s.camera.fov_y_degrees = v
    }),
    ("camera.near", "camera.far", |s, v| s.camera.near = v),
    ("camera.far", "camera.near", |s, v| s.camera.far = v),
    ("field.coverage", "", |s, v| s.field.coverage = v),
];

type CountField = (&'static str, &'static str, fn(&mut Settings, u32));
const COUNT_FIELDS: [CountField; 8] = [
    ("volume.resolution", "", |s, v| s.volume.resolution = v),
    ("volume.light_map_resolution", "", |s, v| {
        s.volume.light_map_resolution = v
    }),
    ("billboards.count", "", |s, v| s.billboards.count = v),
    ("cone_trace.steps", "", |s, v| s.cone_trace.steps = v),
    ("noise.octaves", "", |s, v| s.noise.octaves = v),
    ("noise.min_steps", "noise.max_steps", |s, v| {
        s.noise.min_steps = v
    }),
    ("noise.max_steps", "noise.min_steps", |s, v| {
        s.noise.max_steps = v
    }),
    ("performance.grids_per_frame", "", |s, v| {
        s.performance.grids_per_frame = v
    }),
];

/// `settings` with one field set: valid (true), or refused naming that field (or the one its
/// check relates it to).
fn assert_names(settings: &Settings, key: &str, partner: &str) -> Result<bool, TestCaseError> {
    let Err(e) = settings.validate() else {
        return Ok(true);
    };
    let cumulo::SettingsError::OutOfRange { key: named, .. } = &e else {
        return Err(TestCaseError::fail(format!("not a range error: {e}")));
    };
    prop_assert!(
        named == key || (!partner.is_empty() && named == partner),
        "{} set, and the error names `{}`: {}",
        key,
        named,
        e
    );
    Ok(false)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, .. ProptestConfig::default() })]

    /// One field set to any number, the others valid: accepted (then finite), or refused by
    /// that field's name.
    #[test]
    fn one_bad_field_is_named(
        float in 0..FLOAT_FIELDS.len(),
        count in 0..COUNT_FIELDS.len(),
        x in nasty_f32(),
        n in nasty_u32(),
    ) {
        let (key, partner, set) = FLOAT_FIELDS[float];
        let mut s = Settings::default();
        set(&mut s, x);
        if assert_names(&s, key, partner)? {
            prop_assert!(x.is_finite(), "{} = {} passed", key, x);
        }
        let (key, partner, set) = COUNT_FIELDS[count];
        let mut s = Settings::default();
        set(&mut s, n);
        assert_names(&s, key, partner)?;
    }
}
