//! The checks of [`Scenario::build`]: finite, positive and plausible values,
//! and the library's errors turned into messages that name the key.

use super::*;
use cprrm::actuator::ActuatorError;
use cprrm::control::ControlError;
use cprrm::trajectory::TrajectoryError;
use cprrm::winch::WinchError;

/// A number as the error messages show it: TOML's `nan` and `inf`, plain
/// decimals in the usual range, exponent form outside it (`1e-5`).
pub fn format_number(v: f64) -> String {
    if v.is_nan() {
        "nan".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if v == 0.0 || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

pub(crate) fn num(v: f64) -> String {
    format_number(v)
}

pub(crate) fn nums(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", items.join(", "))
}

pub(crate) fn finite(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be finite, got {}", num(v))))
    }
}

pub(crate) fn positive(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if finite(key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be > 0, got {}", num(v))))
    }
}

pub(crate) fn non_negative(key: &str, v: f64) -> Result<f64, ScenarioError> {
    if finite(key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be >= 0, got {}", num(v))))
    }
}

/// `v` rounded to 5 significant digits.
pub(crate) fn sig5(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return num(v);
    }
    let decimals = (4 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// A drum's error with its lengths in mm and angles in rad, rounded to 5
/// significant digits.
pub(crate) fn winch_text(e: &WinchError) -> String {
    match e {
        WinchError::LengthOutOfRange {
            what,
            value,
            min,
            max,
        } => format!(
            "{what} = {} mm is outside the drum's range [{}, {}] mm",
            sig5(value * 1e3),
            sig5(min * 1e3),
            sig5(max * 1e3)
        ),
        WinchError::BelowAttachment { theta } => format!(
            "winch angle {} rad is below the attachment point (theta >= 0): the cable is fully unwound",
            sig5(*theta)
        ),
        WinchError::OverCapacity {
            theta,
            theta_max,
            layers,
        } => format!(
            "winch angle {} rad exceeds the drum capacity ({} rad, {layers} layers)",
            sig5(*theta),
            sig5(*theta_max)
        ),
        other => other.to_string(),
    }
}

/// `v` within the plausible range `[lo, hi]` of its key: values far
/// outside any real robot (`gear.efficiency = 1e-300`, `carrier.mass_kg =
/// 1e300`) would only overflow the equations to inf or NaN.
pub(crate) fn plausible(key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ScenarioError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(invalid(
            key,
            format!(
                "must lie in the plausible range [{}, {}], got {}",
                num(lo),
                num(hi),
                num(v)
            ),
        ))
    }
}

pub(crate) fn finite_all(key: &str, v: &[f64]) -> Result<(), ScenarioError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(key, format!("must be finite, got {}", nums(v))))
    }
}

/// A winch library error as a `winch[n].<key>` error.
pub(crate) fn winch_error(n: usize, e: WinchError) -> ScenarioError {
    let key = |k: &str| format!("winch[{n}].{k}");
    match e {
        WinchError::InvalidParameter {
            name,
            requirement,
            value,
        } => invalid(
            key(name),
            format!("must be {requirement}, got {}", num(value)),
        ),
        WinchError::GuideInsideDrum { guide_m, r_max_m } => invalid(
            key("guide_point_m"),
            format!(
                "is {guide_m:.4} m from the drum axis, inside the full drum \
                 (outermost moment arm {r_max_m:.4} m); it must be farther out"
            ),
        ),
        WinchError::NonFinite {
            what: "guide point",
            value,
        } => invalid(
            key("guide_point_m"),
            format!("must be finite, got {}", num(value)),
        ),
        other => invalid(format!("winch[{n}]"), format!("is invalid: {other}")),
    }
}

pub(crate) fn trajectory_error(e: TrajectoryError) -> ScenarioError {
    match e {
        TrajectoryError::InvalidParameter {
            name,
            requirement,
            value,
        } => invalid(name, format!("must be {requirement}, got {}", num(value))),
        TrajectoryError::CoincidentPoints { point } => invalid(
            "trajectory.end_m",
            format!(
                "equals trajectory.start_m = {}; a line needs distinct points",
                nums(&point)
            ),
        ),
        TrajectoryError::TooFewPoints { name, min, count } => {
            invalid(name, format!("needs at least {min} points, got {count}"))
        }
        TrajectoryError::Waypoint {
            name,
            index,
            reason,
        } => invalid(format!("{name}[{index}]"), reason),
        TrajectoryError::File { path, line, reason } => invalid(
            "trajectory.file",
            if line == 0 {
                format!("= \"{path}\" {reason}")
            } else {
                format!("= \"{path}\", line {line}: {reason}")
            },
        ),
        TrajectoryError::Infeasible { name, reason } => invalid(name, reason),
        // `TrajectoryError` is non-exhaustive: a variant added to the
        // library is still reported, under its section.
        other => invalid("trajectory", other.to_string()),
    }
}

pub(crate) fn actuator_error(e: ActuatorError) -> ScenarioError {
    match e {
        ActuatorError::InvalidParameter {
            name,
            requirement,
            value,
        } => {
            let name = if name.contains('.') {
                name.to_string()
            } else {
                format!("gear.{name}")
            };
            invalid(name, format!("must be {requirement}, got {}", num(value)))
        }
        other => invalid("motor", other.to_string()),
    }
}

pub(crate) fn control_error(e: ControlError) -> ScenarioError {
    match e {
        ControlError::InvalidParameter {
            name,
            requirement,
            value,
        } => {
            let name = if name == "controller.u_max" {
                "controller.u_max_v"
            } else {
                name
            };
            invalid(name, format!("must be {requirement}, got {}", num(value)))
        }
        ControlError::GainCount { name, got, n } => invalid(
            name,
            format!("has {got} values, but the robot has {n} cables: give one value for all cables or one per cable"),
        ),
        other => invalid("controller", other.to_string()),
    }
}
