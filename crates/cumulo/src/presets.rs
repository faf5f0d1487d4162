//! The built-in presets: the paper's figures and cumulo's default, as TOML files in
//! `crates/cumulo/presets/` that users can copy and edit. They are compiled in, so the library
//! needs no file system.
//!
//! A preset file may start with `extends = "NAME"`: it is then preset NAME with the keys the
//! file writes changed (the paper figures' physical-lighting versions are made so).
//! `cumulo presets show NAME` prints every key of the result.

use crate::error::SettingsError;
use crate::settings::Settings;

/// Every preset, by name, with its TOML text.
pub const PRESETS: [(&str, &str); 16] = [
    ("default", include_str!("../presets/default.toml")),
    (
        "cumulus-physical",
        include_str!("../presets/cumulus-physical.toml"),
    ),
    ("paper-fig4", include_str!("../presets/paper-fig4.toml")),
    ("paper-fig6", include_str!("../presets/paper-fig6.toml")),
    ("paper-fig7", include_str!("../presets/paper-fig7.toml")),
    ("paper-fig8", include_str!("../presets/paper-fig8.toml")),
    ("paper-fig9", include_str!("../presets/paper-fig9.toml")),
    ("paper-fig10", include_str!("../presets/paper-fig10.toml")),
    ("paper-fig11", include_str!("../presets/paper-fig11.toml")),
    ("paper-fig12", include_str!("../presets/paper-fig12.toml")),
    (
        "paper-fig7-physical",
        include_str!("../presets/paper-fig7-physical.toml"),
    ),
    (
        "paper-fig8-physical",
        include_str!("../presets/paper-fig8-physical.toml"),
    ),
    (
        "paper-fig9-physical",
        include_str!("../presets/paper-fig9-physical.toml"),
    ),
    (
        "paper-fig10-physical",
        include_str!("../presets/paper-fig10-physical.toml"),
    ),
    (
        "paper-fig11-physical",
        include_str!("../presets/paper-fig11-physical.toml"),
    ),
    (
        "paper-fig12-physical",
        include_str!("../presets/paper-fig12-physical.toml"),
    ),
];

/// The preset names, in the order [`PRESETS`] lists them.
pub const NAMES: [&str; 16] = {
    let mut names = [""; 16];
    let mut i = 0;
    while i < PRESETS.len() {
        names[i] = PRESETS[i].0;
        i += 1;
    }
    names
};

/// The TOML text of a preset, as shipped.
pub fn preset_text(name: &str) -> Result<&'static str, SettingsError> {
    PRESETS
        .iter()
        .find(|(preset, _)| *preset == name)
        .map(|(_, text)| *text)
        .ok_or_else(|| SettingsError::UnknownPreset { name: name.into() })
}

/// The settings of a preset.
pub fn preset(name: &str) -> Result<Settings, SettingsError> {
    let text = preset_text(name)?;
    let toml_error = |e: &dyn std::fmt::Display| SettingsError::Toml(format!("preset {name}: {e}"));
    let mut table: toml::Table = toml::from_str(text).map_err(|e| toml_error(&e))?;
    let Some(base) = table.remove("extends") else {
        return Settings::from_toml_str(text);
    };
    let base = base
        .as_str()
        .ok_or_else(|| toml_error(&"`extends` must name a preset"))?;
    let mut merged = toml::Table::try_from(preset(base)?).map_err(|e| toml_error(&e))?;
    merge(&mut merged, table);
    let settings: Settings = toml::Value::Table(merged)
        .try_into()
        .map_err(|e| toml_error(&e))?;
    settings.validate()?;
    Ok(settings)
}

/// Writes `overlay`'s keys into `base`, table by table.
fn merge(base: &mut toml::Table, overlay: toml::Table) {
    for (key, value) in overlay {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(changes)) => merge(inner, changes),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// The first line of a preset's comment: what it shows.
pub fn description(name: &str) -> Result<&'static str, SettingsError> {
    let text = preset_text(name)?;
    Ok(text
        .lines()
        .next()
        .map(|line| line.trim_start_matches('#').trim())
        .unwrap_or(""))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_validates() {
        for name in NAMES {
            preset(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(!description(name).expect("known").is_empty());
        }
    }

    #[test]
    fn figure_presets_carry_their_numbers() {
        let fig9 = preset("paper-fig9").expect("fig9");
        assert_eq!(fig9.cone_trace.steps, 22);
        assert_eq!(fig9.cone_trace.down_scaling, 1.52);
        assert_eq!(fig9.noise.persistence, 0.746);
        let fig12 = preset("paper-fig12").expect("fig12");
        assert_eq!(fig12.volume.bounds_max, [9.8; 3]);
        assert_eq!(fig12.noise.frequency, 0.428);
        assert!(!preset("paper-fig4").expect("fig4").noise.enabled);
        assert!(!preset("paper-fig6").expect("fig6").cone_trace.enabled);
    }

    #[test]
    fn physical_figure_presets_extend_the_paper_ones() {
        let paper = preset("paper-fig9").expect("fig9");
        let physical = preset("paper-fig9-physical").expect("fig9 physical");
        assert_eq!(physical.lighting, crate::settings::Lighting::Physical);
        assert_eq!(physical.camera, paper.camera);
        assert_eq!(physical.billboards, paper.billboards);
        assert_eq!(physical.noise.frequency, paper.noise.frequency);
        assert_eq!(physical.volume.resolution, 64);
        assert_eq!(paper.lighting, crate::settings::Lighting::Paper);
    }

    #[test]
    fn unknown_preset_lists_the_known_ones() {
        let message = preset("paper-fig99")
            .expect_err("must be refused")
            .to_string();
        assert!(
            message.contains("paper-fig99") && message.contains("paper-fig9"),
            "{message}"
        );
    }
}
