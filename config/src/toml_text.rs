//! TOML configuration text → config structs, with errors that say where: the dotted field path
//! (`runner.iterations`, `env.reward.sigma`) and the line and column of the offending value.
//! Job specs carry the same text (`spec.config_toml`), so the coordinator's refusals name the
//! field as the CLI's do.

use serde::de::DeserializeOwned;

use crate::ConfigError;

/// Parses `text` into `T`; `root` prefixes every field path (`distill` for a distillation
/// config, empty for a training config). An error names the field (the table, for a syntax
/// error before any field) and, in its message, the line and column.
pub fn parse<T: DeserializeOwned>(text: &str, root: &str) -> Result<T, ConfigError> {
    let join = |path: &str| match (root, path) {
        ("", "") => "config".to_string(),
        (r, "") => r.to_string(),
        ("", p) => p.to_string(),
        (r, p) => format!("{r}.{p}"),
    };
    let de = toml::de::Deserializer::parse(text).map_err(|e| located(&join(""), text, &e))?;
    serde_path_to_error::deserialize::<_, T>(de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let inner = e.into_inner();
        // An unknown key is in the path already; where it is not (an empty path), name it.
        let field = match unknown_field(inner.message()) {
            Some(key) if path.is_empty() => key.to_string(),
            _ => path,
        };
        located(&join(&field), text, &inner)
    })
}

/// The key of serde's "unknown field `x`, expected …" message.
fn unknown_field(message: &str) -> Option<&str> {
    message
        .strip_prefix("unknown field `")
        .and_then(|rest| rest.split('`').next())
}

/// A `ConfigError` for `field` whose message starts with the line and column of the error's span.
fn located(field: &str, text: &str, e: &toml::de::Error) -> ConfigError {
    let message = e.message().trim();
    match e.span() {
        Some(span) => {
            let (line, column) = line_column(text, span.start);
            ConfigError::new(field, format!("line {line}, column {column}: {message}"))
        }
        None => ConfigError::new(field, message),
    }
}

/// 1-based line and column (in characters) of byte offset `at` of `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DistillConfig, TrainConfig};

    #[test]
    fn a_wrongly_typed_value_names_its_dotted_field_and_line() {
        let e =
            parse::<TrainConfig>("num_envs = 8\n\n[runner]\niterations = -5\n", "").unwrap_err();
        assert_eq!(e.field, "runner.iterations", "{e}");
        assert!(e.message.starts_with("line 4, column 14: "), "{e}");
        assert!(e.message.contains("-5"), "{e}");
        let e = parse::<TrainConfig>("[env.reward]\nsigma_root_pos = \"wide\"\n", "").unwrap_err();
        assert!(e.field.starts_with("env.reward."), "{e}");
        assert!(e.message.starts_with("line 2, "), "{e}");
    }

    #[test]
    fn an_unknown_field_is_named_with_its_table() {
        let e = parse::<TrainConfig>("[ppo]\nclip = 0.2\nlearning_ratee = 1e-3\n", "").unwrap_err();
        assert_eq!(e.field, "ppo.learning_ratee", "{e}");
        assert!(e.message.starts_with("line 3, "), "{e}");
        let e = parse::<TrainConfig>("num_envz = 3\n", "").unwrap_err();
        assert_eq!(e.field, "num_envz", "{e}");
        let e = parse::<DistillConfig>("iterationz = 3\n", "distill").unwrap_err();
        assert_eq!(e.field, "distill.iterationz", "{e}");
    }

    #[test]
    fn a_syntax_error_names_the_line() {
        let e = parse::<TrainConfig>("num_envs = 8\n[runner\n", "").unwrap_err();
        assert_eq!(e.field, "config", "{e}");
        assert!(e.message.starts_with("line 2, "), "{e}");
        assert!(parse::<TrainConfig>("", "").is_ok());
    }

    #[test]
    fn columns_count_characters() {
        assert_eq!(line_column("a\nßx = 1", 4), (2, 2));
        assert_eq!(line_column("", 0), (1, 1));
        assert_eq!(line_column("abc", 99), (1, 4));
    }
}
