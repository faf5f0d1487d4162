//! Physical lighting against the path-traced reference set (docs/PHYSICAL.md): prints each
//! scene's relative luminance error and silhouette IoU, fit scenes, held-out scenes and the
//! fresh held-out scenes (never used to choose anything) apart, and can search the octave
//! model's weights on the fit scenes alone.
//!
//! ```sh
//! cargo run --release -p cumulo --example physical_fit                     # the defaults
//! cargo run --release -p cumulo --example physical_fit -- --scenes inside,below
//! cargo run --release -p cumulo --example physical_fit -- --octaves   # multiple = "octaves"
//! cargo run --release -p cumulo --example physical_fit -- --octaves octave_extinction=0.5
//! cargo run --release -p cumulo --example physical_fit -- --search 60  # the octaves' weights
//! # any other scene file of tests/physical (a diagnostic variant) is reported apart
//! ```

#[path = "../tests/physical_scenes/mod.rs"]
mod physical_scenes;

use cumulo::headless::GpuContext;
use cumulo::Settings;
use physical_scenes::{Comparison, Errors, FIT, FRESH, HELD_OUT};

/// `[physical]` keys the search varies, with their ranges.
const SEARCHED: [(&str, f64, f64); 5] = [
    ("multiple_tail", 0.0, 1.0),
    ("powder", 0.0, 1.0),
    ("octave_extinction", 0.3, 0.9),
    ("octave_contribution", 0.5, 1.0),
    ("octave_eccentricity", 0.2, 0.9),
];

/// `settings` with `[physical]` keys replaced.
fn with_physical(settings: &Settings, changes: &[(String, f64)]) -> Settings {
    let mut table: toml::Table =
        toml::from_str(&settings.to_toml_string()).expect("settings as TOML");
    let physical = table
        .get_mut("physical")
        .and_then(toml::Value::as_table_mut)
        .expect("[physical]");
    for (key, value) in changes {
        let old = physical
            .get(key)
            .unwrap_or_else(|| panic!("no key physical.{key}"));
        let new = if old.is_integer() {
            toml::Value::Integer(value.round() as i64)
        } else {
            toml::Value::Float(*value)
        };
        physical.insert(key.clone(), new);
    }
    Settings::from_toml_str(&toml::to_string(&table).expect("TOML")).expect("valid settings")
}

/// `--octaves` (or `--search`, which varies their weights): every scene with
/// `physical.multiple = "octaves"`; else the scenes' own (the default, photons).
fn octaves_asked() -> bool {
    std::env::args().any(|a| a == "--octaves" || a == "--search")
}

fn evaluate(gpu: &GpuContext, names: &[&str], changes: &[(String, f64)]) -> Vec<Errors> {
    let octaves = octaves_asked();
    names
        .iter()
        .map(|name| {
            let mut settings = with_physical(&physical_scenes::scene(name), changes);
            if octaves {
                settings.physical.multiple = cumulo::MultipleScattering::Octaves;
            }
            Comparison::new(gpu, name, &settings).errors()
        })
        .collect()
}

/// What the search minimizes: over the fit scenes, the mean of each scene's mean error plus
/// its bias's size. (Until 2026-12-18 it was half that and half the worst scene's, which let
/// the one scene that no setting moves much, dense-low-sun, set every cloud's brightness:
/// docs/PHYSICAL.md.)
fn cost(errors: &[Errors]) -> f64 {
    let each = errors.iter().map(|e| e.mean + e.bias.abs());
    each.sum::<f64>() / errors.len().max(1) as f64
}

fn report(title: &str, names: &[&str], errors: &[Errors]) {
    println!("{title}");
    println!("  scene               mean  median   p90    bias  pixels  IoU");
    for (name, e) in names.iter().zip(errors) {
        println!(
            "  {name:<18} {:5.1}%  {:5.1}%  {:5.1}%  {:+5.1}%  {:6}  {:.3}",
            e.mean * 100.0,
            e.median * 100.0,
            e.p90 * 100.0,
            e.bias * 100.0,
            e.pixels,
            e.iou
        );
    }
    let (mean, bias) = physical_scenes::mean_and_bias(errors);
    println!(
        "  all                {:5.1}%                  {:+5.1}%",
        mean * 100.0,
        bias * 100.0
    );
}

fn main() {
    let mut changes = Vec::new();
    let mut search = 0u32;
    let mut only: Option<Vec<String>> = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--octaves" {
            continue;
        } else if arg == "--search" {
            search = args.next().and_then(|n| n.parse().ok()).unwrap_or(40);
        } else if arg == "--scenes" {
            only = args
                .next()
                .map(|list| list.split(',').map(str::to_string).collect());
        } else if let Some((key, value)) = arg.split_once('=') {
            let value: f64 = value
                .parse()
                .unwrap_or_else(|_| panic!("{arg}: not a number"));
            changes.push((key.to_string(), value));
        } else {
            panic!(
                "unknown argument {arg}: write key=value, --octaves, --scenes A,B or --search N"
            );
        }
    }
    let pick = |names: &[&'static str]| -> Vec<&'static str> {
        names
            .iter()
            .copied()
            .filter(|n| only.as_ref().is_none_or(|o| o.iter().any(|x| x == n)))
            .collect()
    };
    let (fit, held_out, fresh) = (pick(&FIT), pick(&HELD_OUT), pick(&FRESH));
    // Scene files of tests/physical that are in neither set (diagnostic variants, say).
    let others: Vec<&str> = only
        .iter()
        .flatten()
        .map(String::as_str)
        .filter(|n| !FIT.contains(n) && !HELD_OUT.contains(n) && !FRESH.contains(n))
        .collect();
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN);
    let gpu = pollster::block_on(GpuContext::new(backends)).unwrap_or_else(|e| panic!("{e}"));
    let mut best = (cost(&evaluate(&gpu, &fit, &changes)), changes.clone());
    // A seeded search: each try moves every searched key of the best so far by up to a
    // fifth of its range, the step shrinking as the search goes.
    let mut rng = cumulo::scene::SeededRng::new(2026);
    let defaults = with_physical(&physical_scenes::scene("front-lit"), &changes);
    let default_of = |key: &str| -> f64 {
        let table: toml::Table = toml::from_str(&defaults.to_toml_string()).expect("TOML");
        let value = &table["physical"][key];
        value
            .as_float()
            .or_else(|| value.as_integer().map(|i| i as f64))
            .expect("a number")
    };
    for attempt in 0..search {
        let step = 0.2 * (1.0 - f64::from(attempt) / f64::from(search.max(1)));
        let trial: Vec<(String, f64)> = SEARCHED
            .iter()
            .map(|&(key, lo, hi)| {
                let current = best
                    .1
                    .iter()
                    .find(|(k, _)| k == key)
                    .map_or_else(|| default_of(key), |(_, v)| *v);
                let moved = current + (f64::from(rng.next_unit()) * 2.0 - 1.0) * step * (hi - lo);
                (key.to_string(), moved.clamp(lo, hi))
            })
            .collect();
        let trial_cost = cost(&evaluate(&gpu, &fit, &trial));
        if trial_cost < best.0 {
            println!("try {attempt}: cost {trial_cost:.3} with {trial:?}");
            best = (trial_cost, trial);
        }
    }
    if search > 0 {
        println!("best: cost {:.3} with {:?}", best.0, best.1);
    }
    report("fit scenes", &fit, &evaluate(&gpu, &fit, &best.1));
    report(
        "held-out scenes",
        &held_out,
        &evaluate(&gpu, &held_out, &best.1),
    );
    report(
        "fresh held-out scenes (frozen 2026-12-20: report them, never choose by them)",
        &fresh,
        &evaluate(&gpu, &fresh, &best.1),
    );
    if !others.is_empty() {
        report("other scenes", &others, &evaluate(&gpu, &others, &best.1));
    }
}
