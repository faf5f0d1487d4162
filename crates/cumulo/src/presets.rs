//! The built-in presets: the paper's figures and cumulo's default, as TOML files in
//! `crates/cumulo/presets/` that users can copy and edit. They are compiled in, so the library
//! needs no file system.
//!
//! A preset file, or a user's settings file, may start with `extends = "NAME"`: it is then
//! preset NAME with the keys the file writes changed (the paper figures' physical-lighting
//! versions are made so). NAME may extend another in turn; a cycle or an unknown name is an
//! error that says so. [`settings_from_toml`] lets the caller resolve names that are not
//! presets, such as other files. `cumulo presets show NAME` prints every key of the result.

use crate::error::SettingsError;
use crate::settings::Settings;

/// Every preset, by name, with its TOML text.
pub const PRESETS: [(&str, &str); 25] = [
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
    ("valley", include_str!("../presets/valley.toml")),
    (
        "valley-physical",
        include_str!("../presets/valley-physical.toml"),
    ),
    (
        "scattered-cumulus",
        include_str!("../presets/scattered-cumulus.toml"),
    ),
    ("fair-weather", include_str!("../presets/fair-weather.toml")),
    ("sunset", include_str!("../presets/sunset.toml")),
    ("overcast", include_str!("../presets/overcast.toml")),
    (
        "stratocumulus-deck",
        include_str!("../presets/stratocumulus-deck.toml"),
    ),
    (
        "towering-cumulus",
        include_str!("../presets/towering-cumulus.toml"),
    ),
    ("valley-sky", include_str!("../presets/valley-sky.toml")),
];

/// The preset names, in the order [`PRESETS`] lists them.
pub const NAMES: [&str; 25] = {
    let mut names = [""; 25];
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
    resolve(
        text,
        &format!("preset {name}: "),
        &mut |_| None,
        &mut vec![name.to_string()],
    )
}

/// A base that a settings text's `extends` names, as the caller found it: an identity that
/// tells one base from another (e.g. the file's full path, for finding cycles) and its text.
pub struct Base {
    /// What tells this base apart from every other, e.g. a canonical path.
    pub id: String,
    /// Its TOML text, which may itself start with `extends`.
    pub text: String,
}

/// Settings from TOML text that may start with `extends = "NAME"`. NAME is a preset; where no
/// preset has that name, `find` is asked (`None`: there is no such base; `Some(Err(message))`:
/// there is one but it cannot be read). Unknown keys, wrong types and values out of range are
/// errors naming the key and, in `text` itself, the line; an `extends` chain that comes back
/// to itself is an error naming the chain, which starts at `id` (the text's own identity, as
/// [`Base::id`]).
pub fn settings_from_toml(
    text: &str,
    id: &str,
    find: &mut dyn FnMut(&str) -> Option<Result<Base, String>>,
) -> Result<Settings, SettingsError> {
    resolve(text, "", find, &mut vec![id.to_string()])
}

/// Resolves `text`, whose errors start with `what`, `chain` holding the bases on the way to
/// it, itself last.
fn resolve(
    text: &str,
    what: &str,
    find: &mut dyn FnMut(&str) -> Option<Result<Base, String>>,
    chain: &mut Vec<String>,
) -> Result<Settings, SettingsError> {
    let toml_error = |e: &dyn std::fmt::Display| SettingsError::Toml(format!("{what}{e}"));
    let mut table: toml::Table = toml::from_str(text).map_err(|e| toml_error(&e))?;
    let Some(base) = table.remove("extends") else {
        return Settings::from_toml_str(text).map_err(|e| in_what(e, what));
    };
    let base = base
        .as_str()
        .ok_or_else(|| toml_error(&"`extends` must be a string naming a preset or a file"))?
        .to_string();
    // The keys this text writes, checked on their own so an error names the line.
    toml::from_str::<Settings>(&without_extends(text)).map_err(|e| toml_error(&e))?;
    let (id, base_text, base_what) = match preset_text(&base) {
        Ok(preset_text) => (
            base.clone(),
            preset_text.to_string(),
            format!("preset {base}: "),
        ),
        Err(_) => match find(&base) {
            Some(Ok(found)) => (found.id.clone(), found.text, format!("{}: ", found.id)),
            Some(Err(message)) => {
                return Err(toml_error(&format!("`extends = \"{base}\"`: {message}")))
            }
            None => {
                return Err(toml_error(&format!(
                "`extends = \"{base}\"` names no preset and no settings file: the presets are {}",
                NAMES.join(", ")
            )))
            }
        },
    };
    if chain.contains(&id) {
        chain.push(id);
        return Err(toml_error(&format!(
            "`extends` goes round in a cycle: {}",
            chain.join(" -> ")
        )));
    }
    chain.push(id);
    let base_settings = resolve(&base_text, &base_what, find, chain)?;
    let mut merged = toml::Table::try_from(base_settings).map_err(|e| toml_error(&e))?;
    merge(&mut merged, table);
    let settings: Settings = toml::Value::Table(merged)
        .try_into()
        .map_err(|e| toml_error(&e))?;
    settings.validate().map_err(|e| in_what(e, what))?;
    Ok(settings)
}

/// `text` with its top-level `extends = ...` line blanked (keeping the line numbers).
fn without_extends(text: &str) -> String {
    let mut in_table = false;
    text.lines()
        .map(|line| {
            let trimmed = line.trim_start();
            in_table |= trimmed.starts_with('[');
            let is_extends = !in_table
                && trimmed
                    .strip_prefix("extends")
                    .is_some_and(|rest| rest.trim_start().starts_with('='));
            if is_extends {
                ""
            } else {
                line
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Says which text a TOML error was found in; range errors name their key already.
fn in_what(error: SettingsError, what: &str) -> SettingsError {
    match error {
        SettingsError::Toml(message) if !what.is_empty() => {
            SettingsError::Toml(format!("{what}{message}"))
        }
        other => other,
    }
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
    fn user_settings_extend_presets_and_other_bases_in_chains() {
        let mut none = |_: &str| None;
        let text = "extends = \"paper-fig9\"\n[noise]\nopacity = 6.0\n";
        let settings = settings_from_toml(text, "mine.toml", &mut none).expect("extends a preset");
        let fig9 = preset("paper-fig9").expect("fig9");
        assert_eq!(settings.noise.opacity, 6.0);
        assert_eq!(settings.cone_trace, fig9.cone_trace);
        // Two levels: a file that extends a file that extends a preset (which extends one).
        let mut files = |name: &str| match name {
            "base.toml" => Some(Ok(Base {
                id: "/base.toml".into(),
                text: "extends = \"paper-fig9-physical\"\n[physical]\nalbedo = 0.5\n".into(),
            })),
            _ => None,
        };
        let settings = settings_from_toml(
            "extends = \"base.toml\"\n[physical]\nerosion = 0.25\n",
            "/mine.toml",
            &mut files,
        )
        .expect("two levels");
        assert_eq!(settings.lighting, crate::settings::Lighting::Physical);
        assert_eq!(
            (settings.physical.albedo, settings.physical.erosion),
            (0.5, 0.25)
        );
        assert_eq!(settings.cone_trace, fig9.cone_trace);
    }

    #[test]
    fn extends_cycles_unknown_names_and_bad_keys_are_refused_clearly() {
        let mut cycle = |name: &str| {
            let other = if name == "a.toml" { "b.toml" } else { "a.toml" };
            Some(Ok(Base {
                id: name.into(),
                text: format!("extends = \"{other}\"\n"),
            }))
        };
        let message = settings_from_toml("extends = \"b.toml\"\n", "a.toml", &mut cycle)
            .expect_err("a cycle")
            .to_string();
        assert!(
            message.contains("cycle") && message.contains("a.toml -> b.toml -> a.toml"),
            "{message}"
        );
        let mut none = |_: &str| None;
        let message = settings_from_toml("extends = \"paper-fig99\"\n", "mine.toml", &mut none)
            .expect_err("unknown")
            .to_string();
        assert!(
            message.contains("paper-fig99") && message.contains("paper-fig9,"),
            "{message}"
        );
        let message = settings_from_toml(
            "extends = \"paper-fig9\"\n\n[noise]\nopacty = 2.0\n",
            "mine.toml",
            &mut none,
        )
        .expect_err("unknown key")
        .to_string();
        assert!(
            message.contains("opacty") && message.contains("line 4"),
            "{message}"
        );
        let message = settings_from_toml(
            "extends = \"paper-fig9\"\n[noise]\nopacity = 99.0\n",
            "mine.toml",
            &mut none,
        )
        .expect_err("out of range")
        .to_string();
        assert!(message.contains("noise.opacity"), "{message}");
        let mut unreadable = |_: &str| Some(Err("permission denied".to_string()));
        let message = settings_from_toml("extends = \"x.toml\"\n", "mine.toml", &mut unreadable)
            .expect_err("unreadable")
            .to_string();
        assert!(message.contains("permission denied"), "{message}");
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
