//! The band of a curriculum that follows the time-out fraction of the recent episodes
//! (f_timeout): the penalty curriculum (`[runner.penalty_curriculum]`), the assist curriculum
//! (`[runner.assist]`) and the termination curriculum (`[runner.termination_curriculum]`) move
//! their scale while f_timeout is outside [f_down, f_up].

/// The band of a curriculum that follows the time-out fraction: `PREFIX.timeout_down` and
/// `PREFIX.timeout_up` are fractions of episodes in [0, 1], the first not above the second; the
/// error names the field.
pub(crate) fn check_timeout_band(
    prefix: &str,
    down: f64,
    up: f64,
) -> Result<(), crate::ConfigError> {
    for (name, f) in [("timeout_down", down), ("timeout_up", up)] {
        if !(0.0..=1.0).contains(&f) {
            return Err(crate::ConfigError::new(
                format!("{prefix}.{name}"),
                format!("{f} is not a fraction of episodes in [0, 1]"),
            ));
        }
    }
    if down > up {
        return Err(crate::ConfigError::new(
            format!("{prefix}.timeout_down"),
            format!("{down} is above timeout_up {up}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timeout_band_outside_0_1_or_upside_down_names_its_field() {
        let p = "runner.penalty_curriculum";
        assert!(check_timeout_band(p, 0.5, 0.8).is_ok());
        assert_eq!(
            check_timeout_band(p, 0.5, 1.2).unwrap_err().field,
            "runner.penalty_curriculum.timeout_up"
        );
        assert_eq!(
            check_timeout_band(p, 0.9, 0.8).unwrap_err().field,
            "runner.penalty_curriculum.timeout_down"
        );
    }
}
