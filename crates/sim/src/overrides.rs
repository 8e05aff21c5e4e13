//! Scenario files: a TOML file whose keys override those of a preset.
//!
//! Every key of the file must name a key of the scenario (`walker.speed_m_s`,
//! `[sensor] noise_sigma_level = 3`), with a value of the same type (an
//! integer is accepted where a number is expected). Setting `walker.model`
//! to another model starts that section from the new model's defaults.
//! Errors name the file, the line and the dotted key.

use std::path::Path;

use config::{key_line, line_of};
use toml::de::DeTable;
use toml::{Table, Value};

use crate::scenario::Scenario;
use crate::walker::WalkerParams;
use crate::SimError;

/// Applies the overrides in `text` to `base`, then validates the result.
pub(crate) fn apply(base: Scenario, text: &str, path: &Path, foreign: &[&str]) -> Result<Scenario, SimError> {
    let error = |line: usize, field: &str, message: String| SimError::Scenario {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message,
    };
    let spans = DeTable::parse(text).map_err(|e| {
        let line = e.span().map_or(1, |s| line_of(text, s.start));
        error(line, "syntax", e.message().trim().to_string())
    })?;
    let mut user: Table =
        toml::from_str(text).map_err(|e| error(1, "syntax", e.message().trim().to_string()))?;
    user.retain(|key, _| !foreign.contains(&key));
    let spans = spans.get_ref();
    let line_for = |field: &str| key_line(spans, text, field);

    let mut merged = Table::try_from(&base).map_err(|e| error(1, "scenario", e.to_string()))?;
    if let Some(model) = user
        .get("walker")
        .and_then(|w| w.get("model"))
        .and_then(Value::as_str)
    {
        let preset_model = merged
            .get("walker")
            .and_then(|w| w.get("model"))
            .and_then(Value::as_str);
        if preset_model != Some(model) {
            let defaults = WalkerParams::defaults_for(model).ok_or_else(|| {
                error(
                    line_for("walker.model"),
                    "walker.model",
                    format!(
                        "unknown walker model `{model}`; the models are: {}",
                        WalkerParams::MODELS.join(", ")
                    ),
                )
            })?;
            let value = Value::try_from(defaults).map_err(|e| error(1, "walker", e.to_string()))?;
            merged.insert("walker".to_string(), value);
        }
    }
    let mut unlisted = Vec::new();
    merge(
        &mut merged,
        &user,
        "",
        &mut unlisted,
        &|field: &str, message: String| error(line_for(field), field, message),
    )?;
    let scenario: Scenario = Value::Table(merged).try_into().map_err(|e: toml::de::Error| {
        let message = e.message().trim().to_string();
        // A key the preset leaves unset (an optional one) or an unknown one:
        // point at the first such key the message names.
        let culprit = unlisted.iter().find(|f: &&String| {
            f.rsplit('.')
                .next()
                .is_some_and(|k| message.contains(&format!("`{k}`")))
        });
        match culprit {
            Some(field) => error(line_for(field), field, message),
            None => error(1, "scenario", message),
        }
    })?;
    scenario.validate().map_err(|e| match e {
        SimError::InvalidParameter { field, message } => error(line_for(&field), &field, message),
        other => other,
    })?;
    Ok(scenario)
}

/// Merges `user` into `into`. Keys absent from `into` are refused if `into`
/// is a plain table of known keys; inside a table that has optional keys
/// (those a preset may leave unset) they are copied and listed in
/// `unlisted`, for the final typed deserialisation to judge.
fn merge(
    into: &mut Table,
    user: &Table,
    prefix: &str,
    unlisted: &mut Vec<String>,
    error: &dyn Fn(&str, String) -> SimError,
) -> Result<(), SimError> {
    for (key, value) in user {
        let field = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let Some(existing) = into.get_mut(key) else {
            if OPTIONAL_KEYS.contains(&field.as_str()) {
                into.insert(key.clone(), value.clone());
                unlisted.push(field);
                continue;
            }
            let known: Vec<&str> = into.keys().map(String::as_str).collect();
            return Err(error(
                &field,
                format!("unknown key; expected one of: {}", known.join(", ")),
            ));
        };
        match (existing, value) {
            (Value::Table(base), Value::Table(over)) => merge(base, over, &field, unlisted, error)?,
            (slot @ Value::Float(_), Value::Integer(i)) => *slot = Value::Float(*i as f64),
            (slot, over) if std::mem::discriminant(slot) == std::mem::discriminant(over) => {
                *slot = over.clone()
            }
            (slot, over) => {
                return Err(error(
                    &field,
                    format!("expected {}, found {}", slot.type_str(), over.type_str()),
                ))
            }
        }
    }
    Ok(())
}

/// Keys whose value may be absent from a scenario (an `Option` left unset),
/// so that a preset's TOML does not list them.
const OPTIONAL_KEYS: [&str; 1] = ["walker.rotation_rad"];

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn load(text: &str) -> Result<Scenario, SimError> {
        apply(Scenario::atta(), text, &PathBuf::from("my.toml"), &["tracker"])
    }

    fn scenario_error(text: &str) -> (usize, String, String) {
        match load(text) {
            Err(SimError::Scenario {
                line, field, message, ..
            }) => (line, field, message),
            other => panic!("expected a scenario error, got {other:?}"),
        }
    }

    #[test]
    fn overrides_only_what_is_given() {
        let s = load("duration_s = 30\n[sensor]\nnoise_sigma_level = 4.5\n").unwrap();
        assert_eq!(s.duration_s, 30.0);
        assert_eq!(s.sensor.noise_sigma_level, 4.5);
        assert_eq!(s.fps, Scenario::atta().fps);
        assert_eq!(s.walker, Scenario::atta().walker);
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let (line, field, message) = scenario_error("fps = 30\n\n[walker]\nspeed_m_s = 0.01\nwings = 2\n");
        assert_eq!((line, field.as_str()), (5, "walker.wings"));
        assert!(
            message.contains("unknown key") && message.contains("speed_m_s"),
            "{message}"
        );
    }

    #[test]
    fn negative_length_names_line_and_key() {
        let (line, field, message) = scenario_error("[body]\nlevel = 20\nlength_m = -0.01\n");
        assert_eq!((line, field.as_str()), (3, "body.length_m"));
        assert!(message.contains("-0.01"), "{message}");
    }

    #[test]
    fn wrong_type_and_syntax_errors_name_the_line() {
        let (line, field, message) = scenario_error("\nduration_s = \"long\"\n");
        assert_eq!((line, field.as_str()), (2, "duration_s"));
        assert!(message.contains("expected float"), "{message}");
        let (line, _, _) = scenario_error("fps = 30\nduration_s = = 3\n");
        assert_eq!(line, 2);
    }

    #[test]
    fn foreign_tables_are_left_alone() {
        let s = load("duration_s = 5\n[tracker]\nanything = 1\n").unwrap();
        assert_eq!(s.duration_s, 5.0);
    }

    #[test]
    fn switching_walker_model_starts_from_its_defaults() {
        let s = load("[walker]\nmodel = \"levy\"\n").unwrap();
        assert!(matches!(s.walker, WalkerParams::Levy(_)));
        let (line, field, _) = scenario_error("[walker]\nmodel = \"bee\"\n");
        assert_eq!((line, field.as_str()), (2, "walker.model"));
    }

    #[test]
    fn the_error_message_reads_well() {
        let e = load("[body]\nlength_m = -0.01\n").unwrap_err().to_string();
        assert!(e.starts_with("my.toml:2: body.length_m:"), "{e}");
    }
}
