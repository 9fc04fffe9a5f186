//! A scale that the learner anneals by how the policy fares, shared by the curricula that take
//! help away as the policy learns: the assistive root wrench (`[runner.assist]`, s scales the
//! wrench) and the termination curriculum (`[runner.termination_curriculum]`, the termination
//! thresholds are widened by the factor 1 + s). It starts at s₀ and follows the fraction f of
//! recent episodes that ended by time-out (the clip's end, not a fall): s ← s − δ if f > f_up
//! (the policy manages: take help away), s ← s + δ if f < f_down (it is overwhelmed: give some
//! back), clamped to [0, s₀]. The rule is additive so that s reaches 0 exactly, where the help
//! is gone; with f_up = f_down = 0 it falls by δ at every iteration in which any episode reaches
//! its clip's end (a fixed-rate anneal once the policy completes anything).

use serde::{Deserialize, Serialize};

/// A scale s ∈ [0, s₀] that follows the time-out fraction f of the recent episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnnealedScale {
    /// Off: s = 0 throughout (no help at all).
    pub enabled: bool,
    /// s₀, the first and largest scale.
    pub initial: f64,
    /// f_up: above this fraction of recent episodes ending by time-out, s decreases.
    pub timeout_up: f64,
    /// f_down: below this fraction, s increases.
    pub timeout_down: f64,
    /// δ, the change of s per iteration.
    pub step: f64,
}

impl Default for AnnealedScale {
    fn default() -> Self {
        AnnealedScale {
            enabled: false,
            initial: 1.0,
            timeout_up: 0.5,
            timeout_down: 0.25,
            step: 0.005,
        }
    }
}

impl AnnealedScale {
    /// The scale a run starts with: s₀ when enabled, else 0.
    pub fn start(&self) -> f64 {
        if self.enabled {
            self.initial
        } else {
            0.0
        }
    }

    /// The next scale given the current one and the fraction of recent episodes that ended by
    /// time-out (NaN: no episode ended yet, the scale is kept).
    pub fn next(&self, scale: f64, timeout_fraction: f64) -> f64 {
        if !self.enabled {
            return 0.0;
        }
        if timeout_fraction.is_nan() {
            return scale;
        }
        let s = if timeout_fraction > self.timeout_up {
            scale - self.step
        } else if timeout_fraction < self.timeout_down {
            scale + self.step
        } else {
            scale
        };
        s.clamp(0.0, self.initial)
    }

    /// Checks the rule's numbers; the error names the field under `prefix` (`runner.assist`,
    /// `runner.termination_curriculum`).
    pub fn validate(&self, prefix: &str) -> Result<(), crate::ConfigError> {
        crate::timeout_band::check_timeout_band(prefix, self.timeout_down, self.timeout_up)?;
        non_negative(prefix, &[("initial", self.initial), ("step", self.step)])
    }
}

/// Every `(name, x)` zero or positive and finite; the error names `prefix.name`.
pub(crate) fn non_negative(prefix: &str, fields: &[(&str, f64)]) -> Result<(), crate::ConfigError> {
    for &(name, x) in fields {
        if !(x.is_finite() && x >= 0.0) {
            return Err(crate::ConfigError::new(
                format!("{prefix}.{name}"),
                format!("must be zero or positive and finite, got {x}"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_anneals_to_exactly_zero_and_comes_back_when_the_policy_fails() {
        let c = AnnealedScale {
            enabled: true,
            ..AnnealedScale::default()
        };
        assert_eq!(c.start(), 1.0);
        assert_eq!(c.next(0.5, 0.9), 0.5 - c.step);
        assert_eq!(c.next(0.5, 0.1), 0.5 + c.step);
        assert_eq!(c.next(0.5, 0.4), 0.5);
        assert_eq!(c.next(0.5, f64::NAN), 0.5);
        let mut s = c.start();
        for _ in 0..1000 {
            s = c.next(s, 1.0);
        }
        assert_eq!(
            s, 0.0,
            "a policy that always succeeds ends with no assist at all"
        );
        for _ in 0..1000 {
            s = c.next(s, 0.0);
        }
        assert_eq!(s, c.initial, "never above s0");
        let off = AnnealedScale::default();
        assert_eq!(off.start(), 0.0);
        assert_eq!(off.next(0.7, 0.0), 0.0);
    }

    #[test]
    fn a_zero_band_anneals_at_a_fixed_rate_once_anything_times_out() {
        let c = AnnealedScale {
            enabled: true,
            timeout_up: 0.0,
            timeout_down: 0.0,
            step: 0.25,
            ..AnnealedScale::default()
        };
        assert!(c.validate("runner.termination_curriculum").is_ok());
        assert_eq!(c.next(1.0, 0.0), 1.0, "nothing completed: kept");
        assert_eq!(c.next(1.0, 0.01), 0.75);
        assert_eq!(c.next(0.25, 0.01), 0.0);
        assert_eq!(c.next(0.0, 0.01), 0.0, "never below 0");
    }

    #[test]
    fn bad_numbers_name_their_field() {
        let c = AnnealedScale {
            step: -0.1,
            ..AnnealedScale::default()
        };
        let e = c.validate("runner.termination_curriculum").unwrap_err();
        assert_eq!(e.field, "runner.termination_curriculum.step", "{e}");
        let c = AnnealedScale {
            timeout_up: 1.5,
            ..AnnealedScale::default()
        };
        let e = c.validate("runner.assist").unwrap_err();
        assert_eq!(e.field, "runner.assist.timeout_up", "{e}");
        assert!(AnnealedScale::default().validate("runner.assist").is_ok());
    }
}
