//! What every request of the library shares (foundation layer): the refusal of a value
//! before any work, naming the field, the value and the limit, and the checks most
//! fields need. Each request (a flight, a study, a batch) builds on these, so a front
//! end renders every refusal the same way.

use crate::limits::fmt_value;

/// A value of a request refused before any work. `field` is the request's field name
/// (`duration_s`, `gusts[1]`); `message` follows it (`must be a positive number, got
/// -5`) and names any other field in backticks (`` `duration_s` ``), so a front end
/// can spell both its own way (`--duration-s`, `duration_s`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct RequestError {
    /// The field the user got wrong.
    pub field: String,
    /// What is wrong with it, other fields in backticks.
    pub message: String,
}

impl RequestError {
    /// An error of `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }

    /// The message with every backticked field name spelt by `name` (the field
    /// itself is not included).
    pub fn render_message(&self, name: &dyn Fn(&str) -> String) -> String {
        let mut out = String::with_capacity(self.message.len());
        let mut parts = self.message.split('`');
        if let Some(first) = parts.next() {
            out.push_str(first);
        }
        for (k, p) in parts.enumerate() {
            if k % 2 == 0 {
                out.push_str(&name(p));
            } else {
                out.push_str(p);
            }
        }
        out
    }
}

/// `field` must be finite and within `[lo, hi]` (`unit` for the message).
pub fn within(field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), RequestError> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(RequestError::new(
            field,
            format!("must be between {lo} and {hi} {unit}, got {}", fmt_value(v)),
        ));
    }
    Ok(())
}

/// `field` must be finite and positive.
pub fn positive(field: &str, v: f64) -> Result<(), RequestError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(RequestError::new(
            field,
            format!("must be a positive number, got {}", fmt_value(v)),
        ));
    }
    Ok(())
}

/// Worker threads: `given`, 1 to [`crate::limits::MAX_THREADS`], or the library's
/// default (every core, `limits::default_threads`). The one thread rule of every request
/// and front end.
pub fn threads(field: &str, given: Option<usize>) -> Result<usize, RequestError> {
    use crate::limits::MAX_THREADS;
    match given {
        Some(0) => Err(RequestError::new(field, "must be at least 1, got 0")),
        Some(n) if n > MAX_THREADS => Err(RequestError::new(
            field,
            format!("{n} is above the limit of {MAX_THREADS} threads (docs/limits.md)"),
        )),
        Some(n) => Ok(n),
        None => Ok(crate::limits::default_threads()),
    }
}

/// `field` was given but does nothing without `needs`.
pub fn unused(field: &str, given: bool, needs: &str) -> Result<(), RequestError> {
    if given {
        return Err(RequestError::new(
            field,
            format!("does nothing without `{needs}`; remove it"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_are_one_to_the_limit_or_every_core() {
        assert_eq!(threads("threads", Some(3)), Ok(3));
        assert_eq!(
            threads("threads", None),
            Ok(crate::limits::default_threads())
        );
        let e = threads("threads", Some(0)).unwrap_err();
        assert_eq!(e.to_string(), "threads: must be at least 1, got 0");
        let e = threads("threads", Some(100_000)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "threads: 100000 is above the limit of 256 threads (docs/limits.md)"
        );
    }

    #[test]
    fn refusals_name_the_field_the_value_and_the_limit() {
        let e = within("duty_pct", f64::NAN, 0.0, 100.0, "%").unwrap_err();
        assert_eq!(e.field, "duty_pct");
        assert_eq!(e.message, "must be between 0 and 100 %, got NaN");
        assert!(within("duty_pct", 100.0, 0.0, 100.0, "%").is_ok());
        let e = positive("step_s", 0.0).unwrap_err();
        assert_eq!(e.to_string(), "step_s: must be a positive number, got 0");
        assert!(unused("seed", false, "turbulence").is_ok());
        let e = unused("seed", true, "turbulence").unwrap_err();
        let flag = |f: &str| format!("--{}", f.replace('_', "-"));
        assert_eq!(
            e.render_message(&flag),
            "does nothing without --turbulence; remove it"
        );
    }
}
