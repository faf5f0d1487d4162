//! Settings from a TOML file loaded as a Bevy asset: applied to the camera's clouds (and so to
//! what the render world draws, `CloudFrame`), applied again when the file changes and is
//! reloaded (what Bevy's file watcher does on a change, with the `hot-reload` feature), and a
//! bad file refused by name with the clouds keeping their settings.

use std::path::PathBuf;

use bevy::asset::{AssetLoadFailedEvent, AssetPlugin};
use bevy::prelude::*;
use cumulo_bevy::{CloudFrame, CloudSettings, CloudSettingsHandle, CumuloClouds, CumuloPlugin};

/// The load failures seen, as text.
#[derive(Resource, Default)]
struct Failures(Vec<String>);

fn collect_failures(
    mut failures: MessageReader<AssetLoadFailedEvent<CloudSettings>>,
    mut seen: ResMut<Failures>,
) {
    seen.0
        .extend(failures.read().map(|failure| failure.error.to_string()));
}

/// A folder of this test's own: the tests run at once, and each removes its folder at the end.
fn folder(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "cumulo-bevy-settings-{}-{test}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    dir
}

fn app(dir: &std::path::Path) -> App {
    let mut app = App::new();
    app.add_plugins(
        cumulo_bevy::headless_plugins()
            .set(AssetPlugin {
                file_path: dir.to_string_lossy().into_owned(),
                watch_for_changes_override: Some(cfg!(feature = "hot-reload")),
                ..default()
            })
            .disable::<bevy::log::LogPlugin>(),
    )
    .add_plugins(CumuloPlugin)
    .init_resource::<Failures>()
    .add_systems(Update, collect_failures)
    .add_systems(
        Startup,
        |mut commands: Commands, assets: Res<AssetServer>| {
            commands.spawn((
                CumuloClouds::new(cumulo::Settings::default()),
                CloudSettingsHandle(assets.load("sky.toml")),
            ));
        },
    );
    app.finish();
    app.cleanup();
    app
}

/// Updates until `done` holds (at most 200 frames, 10 ms apart: the loads are asynchronous).
fn run_until(app: &mut App, mut done: impl FnMut(&mut App) -> bool) -> bool {
    for _ in 0..200 {
        app.update();
        if done(app) {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    false
}

fn clouds(app: &mut App) -> (cumulo::Settings, Option<cumulo::Settings>) {
    let world = app.world_mut();
    let mut query = world.query::<(&CumuloClouds, Option<&CloudFrame>)>();
    let (clouds, frame) = query.single(world).expect("one entity with clouds");
    (clouds.settings.clone(), frame.map(|f| f.settings.clone()))
}

#[test]
fn a_settings_file_is_applied_reloaded_and_a_bad_one_refused() {
    let dir = folder("applied");
    let file = dir.join("sky.toml");
    // The file extends another file, which extends a preset.
    std::fs::write(
        dir.join("base.toml"),
        "extends = \"paper-fig9\"\n[noise]\nopacity = 2.5\n",
    )
    .expect("write");
    std::fs::write(&file, "extends = \"base.toml\"\n[noise]\nfrequency = 2.0\n").expect("write");
    let mut app = app(&dir);
    let fig9 = cumulo::presets::preset("paper-fig9").expect("preset");
    let loaded = run_until(&mut app, |app| clouds(app).0.noise.opacity == 2.5);
    assert!(loaded, "the file's settings reached the camera");
    let (settings, frame) = clouds(&mut app);
    assert_eq!(
        settings.billboards, fig9.billboards,
        "extends took the preset"
    );
    assert_eq!(
        frame.map(|f| f.noise.opacity),
        Some(2.5),
        "and the frame drawn"
    );

    // A change on disk, reloaded.
    std::fs::write(&file, "extends = \"paper-fig9\"\n[noise]\nopacity = 1.25\n").expect("write");
    app.world().resource::<AssetServer>().reload("sky.toml");
    let reloaded = run_until(&mut app, |app| clouds(app).0.noise.opacity == 1.25);
    assert!(reloaded, "the changed file reached the camera");

    // A bad file: refused by name, the clouds keep 1.25; then a cycle of two files.
    std::fs::write(&file, "[noise]\nopacity = -4.0\n").expect("write");
    app.world().resource::<AssetServer>().reload("sky.toml");
    let refused = run_until(&mut app, |app| {
        !app.world().resource::<Failures>().0.is_empty()
    });
    assert!(refused, "the bad file's load failed");
    std::fs::write(dir.join("base.toml"), "extends = \"sky.toml\"\n").expect("write");
    std::fs::write(&file, "extends = \"base.toml\"\n").expect("write");
    app.world().resource::<AssetServer>().reload("sky.toml");
    let refused = run_until(&mut app, |app| {
        app.world().resource::<Failures>().0.len() >= 2
    });
    assert!(refused, "the cycle's load failed");
    for _ in 0..5 {
        app.update();
    }
    let failures = app.world().resource::<Failures>().0.clone();
    assert!(
        failures[0].contains("noise.opacity"),
        "the error names the value: {failures:?}"
    );
    assert!(
        failures.iter().any(|f| f.contains("cycle")),
        "the cycle is named: {failures:?}"
    );
    assert_eq!(
        clouds(&mut app).0.noise.opacity,
        1.25,
        "the settings stayed"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// With the `hot-reload` feature, Bevy's file watcher sees the change: no `reload` call.
#[cfg(feature = "hot-reload")]
#[test]
fn a_settings_file_changed_on_disk_is_hot_reloaded() {
    let dir = folder("watched");
    let file = dir.join("sky.toml");
    std::fs::write(&file, "[noise]\nopacity = 2.5\n").expect("write");
    let mut app = app(&dir);
    assert!(
        run_until(&mut app, |app| clouds(app).0.noise.opacity == 2.5),
        "the file's settings reached the camera"
    );
    std::fs::write(&file, "[noise]\nopacity = 0.75\n").expect("write");
    let watched = (0..10).any(|_| run_until(&mut app, |app| clouds(app).0.noise.opacity == 0.75));
    assert!(watched, "the change on disk reached the camera");
    let _ = std::fs::remove_dir_all(&dir);
}
