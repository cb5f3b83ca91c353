//! Actuators: DC motor + gear + drum, reduced to the voltage coefficients
//! `G_v`, `L_v`, `S_v` of eq. (42) (`docs/model.md`, section 4).
//!
//! All quantities are referred to the *winch shaft*: `theta` \[rad\] is the
//! winch angle, `M_M` [N m] the load torque the cable exerts on the winch
//! (positive when it opposes positive `thetadot`). The motor shaft turns
//! `N theta`. The motor inductance is neglected, as in the paper, so the
//! armature equation is `u = R_r i + C_E N thetadot`.
//!
//! Torque balance on the motor shaft, with the gear passing `N eta` times its
//! input torque to the winch shaft, where the drum inertia `J_d` and the load
//! act:
//!
//! ```text
//! J_r N thetaddot = C_M i - B_C N thetadot - (J_d thetaddot + M_M) / (N eta)
//! ```
//!
//! Eliminating `i` gives eq. (42), `u = G_v thetaddot + L_v thetadot + S_v M_M`.
//!
//! The constant-efficiency gear is the model of section 4: it also divides
//! by `eta` when the load back-drives the gear, so [`PowerBreakdown::gear_loss`]
//! is negative then. This is a property of that model, not of real gears.

use serde::{Deserialize, Serialize};

/// Errors of actuator parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ActuatorError {
    /// A parameter is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name, as the struct field path (`motor.resistance_ohm`).
        name: &'static str,
        /// What the value must satisfy.
        requirement: &'static str,
        /// The value that was given.
        value: f64,
    },
}

/// Permanent-magnet DC motor without inductance (paper, eq. 42).
///
/// Defaults are the assumed 12 V, 26 mm coreless motor of `docs/model.md`,
/// section 6; replace them with a datasheet.
///
/// This is also the `[motor]` table of a scenario (every key optional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DcMotor {
    /// Armature resistance `R_r` \[Ohm\] (default 1.55).
    pub resistance_ohm: f64,
    /// Torque constant `C_M` [N m/A] (default 0.0191).
    pub torque_constant_nm_per_a: f64,
    /// Back-EMF constant `C_E` [V s/rad] (default 0.0191; equals `C_M` in SI
    /// for an ideal motor).
    pub back_emf_v_s_per_rad: f64,
    /// Rotor inertia `J_r` [kg m^2] (default 1.3e-6).
    pub rotor_inertia_kg_m2: f64,
    /// Viscous friction `B_C` on the motor shaft [N m s/rad] (default 2.3e-6).
    pub viscous_friction_nm_s_per_rad: f64,
    /// Rated voltage \[V\] (paper: 12); the controller clamps to it.
    pub rated_voltage_v: f64,
    /// Peak current rating \[A\] (default 5, assumed for the motor class);
    /// `cprrm check` and the run summary compare the current against it.
    pub rated_current_a: f64,
    /// Speed rating of the motor shaft [rad/s] (default 600, about 5700
    /// rpm, assumed); compared against `N thetadot`.
    pub rated_speed_rad_per_s: f64,
    /// Continuous (thermal) current rating \[A\], > 0: the run's RMS current
    /// is compared against it. Default (omitted): `rated_current_a`. The
    /// paper gives one rated current, and a DC motor datasheet's "nominal"
    /// current is its continuous, thermal one; where a datasheet gives a
    /// higher peak, set `rated_current_a` to the peak and this key to the
    /// nominal current.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rated_continuous_current_a: Option<f64>,
}

impl DcMotor {
    /// The continuous current rating \[A\] (`rated_continuous_current_a`,
    /// or `rated_current_a` when it is not given).
    pub fn continuous_current_a(&self) -> f64 {
        self.rated_continuous_current_a
            .unwrap_or(self.rated_current_a)
    }
}

impl Default for DcMotor {
    fn default() -> Self {
        Self {
            resistance_ohm: 1.55,
            torque_constant_nm_per_a: 0.0191,
            back_emf_v_s_per_rad: 0.0191,
            rotor_inertia_kg_m2: 1.3e-6,
            viscous_friction_nm_s_per_rad: 2.3e-6,
            rated_voltage_v: 12.0,
            rated_current_a: 5.0,
            rated_speed_rad_per_s: 600.0,
            rated_continuous_current_a: None,
        }
    }
}

/// Gear between motor and winch, with constant efficiency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gear {
    /// Ratio `N` [-]: motor turns per winch turn (default 1, direct drive).
    pub ratio: f64,
    /// Efficiency `eta` [-] in (0, 1] (default 1).
    pub efficiency: f64,
}

impl Default for Gear {
    fn default() -> Self {
        Self {
            ratio: 1.0,
            efficiency: 1.0,
        }
    }
}

/// The coefficients of eq. (42), referred to the winch shaft.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveCoefficients {
    /// `G_v` [V s^2/rad]: voltage per winch angular acceleration.
    pub g_v: f64,
    /// `L_v` [V s/rad]: voltage per winch angular velocity.
    pub l_v: f64,
    /// `S_v` [V/(N m)]: voltage per load torque.
    pub s_v: f64,
}

/// Power flows of a drive at one instant \[W\]; see [`Drive::power`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerBreakdown {
    /// Electrical input `u i` \[W\].
    pub electrical: f64,
    /// Armature copper loss `R_r i^2` \[W\].
    pub resistive: f64,
    /// Motor viscous loss `B_C (N thetadot)^2` \[W\].
    pub friction: f64,
    /// Gear loss `(1/eta - 1) (J_d thetaddot + M_M) thetadot` \[W\]; zero for
    /// `eta = 1`, negative when the load back-drives the gear.
    pub gear_loss: f64,
    /// Rate of kinetic energy of rotor and drum,
    /// `(N^2 J_r + J_d) thetadot thetaddot` \[W\].
    pub kinetic_rate: f64,
    /// Power delivered to the cable, `M_M thetadot` \[W\].
    pub load: f64,
    /// Electromechanical conversion mismatch `(C_E - C_M) N thetadot i` \[W\];
    /// zero when `C_E = C_M`, as SI requires of an ideal motor.
    pub conversion: f64,
}

impl PowerBreakdown {
    /// `electrical` minus the sum of all other terms \[W\]. Zero up to rounding
    /// when the inputs of [`Drive::power`] satisfy eq. (42).
    pub fn residual(&self) -> f64 {
        self.electrical
            - (self.resistive
                + self.friction
                + self.gear_loss
                + self.kinetic_rate
                + self.load
                + self.conversion)
    }
}

/// One winch drive: motor, gear and drum.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Drive {
    /// The motor (default [`DcMotor::default`]).
    pub motor: DcMotor,
    /// The gear (default direct drive).
    pub gear: Gear,
    /// Drum inertia `J_d` about the winch axis [kg m^2] (default 0).
    pub drum_inertia_kg_m2: f64,
}

impl Drive {
    /// Coefficients of eq. (42) referred to the winch shaft (section 4):
    /// `G_v = N J_r R_r / C_M + J_d R_r / (N eta C_M)`,
    /// `L_v = N (R_r B_C / C_M + C_E)`, `S_v = R_r / (N eta C_M)`.
    pub fn coefficients(&self) -> DriveCoefficients {
        let m = &self.motor;
        let (n, eta) = (self.gear.ratio, self.gear.efficiency);
        let (r, c_m) = (m.resistance_ohm, m.torque_constant_nm_per_a);
        DriveCoefficients {
            g_v: n * m.rotor_inertia_kg_m2 * r / c_m
                + self.drum_inertia_kg_m2 * r / (n * eta * c_m),
            l_v: n * (r * m.viscous_friction_nm_s_per_rad / c_m + m.back_emf_v_s_per_rad),
            s_v: r / (n * eta * c_m),
        }
    }

    /// Motor voltage \[V\] for winch acceleration `thetaddot` [rad/s^2],
    /// velocity `thetadot` [rad/s] and load torque `m_load` [N m], eq. (42):
    /// `u = G_v thetaddot + L_v thetadot + S_v M_M`.
    pub fn voltage(&self, thetaddot: f64, thetadot: f64, m_load: f64) -> f64 {
        let c = self.coefficients();
        c.g_v * thetaddot + c.l_v * thetadot + c.s_v * m_load
    }

    /// Winch acceleration [rad/s^2] from voltage `u` \[V\], velocity
    /// `thetadot` [rad/s] and load `m_load` [N m]: eq. (42) solved for
    /// `thetaddot`.
    pub fn acceleration(&self, u: f64, thetadot: f64, m_load: f64) -> f64 {
        let c = self.coefficients();
        (u - c.l_v * thetadot - c.s_v * m_load) / c.g_v
    }

    /// Armature current \[A\] at voltage `u` \[V\] and winch velocity `thetadot`
    /// [rad/s]: `i = (u - C_E N thetadot) / R_r`.
    pub fn current(&self, u: f64, thetadot: f64) -> f64 {
        let m = &self.motor;
        (u - m.back_emf_v_s_per_rad * self.gear.ratio * thetadot) / m.resistance_ohm
    }

    /// Power flows \[W\] at voltage `u` \[V\], winch velocity `thetadot` [rad/s],
    /// acceleration `thetaddot` [rad/s^2] and load `m_load` [N m].
    ///
    /// The current comes from `u`, the mechanical terms from the motion. When
    /// the four inputs satisfy eq. (42) (as along a simulated trajectory),
    /// `electrical = resistive + friction + gear_loss + kinetic_rate + load +
    /// conversion` holds identically; [`PowerBreakdown::residual`] measures
    /// any inconsistency.
    pub fn power(&self, u: f64, thetadot: f64, thetaddot: f64, m_load: f64) -> PowerBreakdown {
        let m = &self.motor;
        let (n, eta) = (self.gear.ratio, self.gear.efficiency);
        let i = self.current(u, thetadot);
        let motor_speed = n * thetadot;
        let gear_output_torque = self.drum_inertia_kg_m2 * thetaddot + m_load;
        PowerBreakdown {
            electrical: u * i,
            resistive: m.resistance_ohm * i * i,
            friction: m.viscous_friction_nm_s_per_rad * motor_speed * motor_speed,
            gear_loss: (1.0 / eta - 1.0) * gear_output_torque * thetadot,
            kinetic_rate: (n * n * m.rotor_inertia_kg_m2 + self.drum_inertia_kg_m2)
                * thetadot
                * thetaddot,
            load: m_load * thetadot,
            conversion: (m.back_emf_v_s_per_rad - m.torque_constant_nm_per_a) * motor_speed * i,
        }
    }

    /// Checks every parameter: finite; resistance, constants, rotor inertia,
    /// rated voltage and gear ratio > 0; friction and drum inertia >= 0
    /// (an ideal frictionless motor divides by nothing); efficiency in (0, 1].
    ///
    /// The error names the field, e.g.
    /// `motor.resistance_ohm must be > 0, got -1`.
    pub fn validate(&self) -> Result<(), ActuatorError> {
        let m = &self.motor;
        let positive = [
            ("motor.resistance_ohm", m.resistance_ohm),
            ("motor.torque_constant_nm_per_a", m.torque_constant_nm_per_a),
            ("motor.back_emf_v_s_per_rad", m.back_emf_v_s_per_rad),
            ("motor.rotor_inertia_kg_m2", m.rotor_inertia_kg_m2),
            ("motor.rated_voltage_v", m.rated_voltage_v),
            ("motor.rated_current_a", m.rated_current_a),
            ("motor.rated_speed_rad_per_s", m.rated_speed_rad_per_s),
            ("motor.rated_continuous_current_a", m.continuous_current_a()),
            ("gear.ratio", self.gear.ratio),
        ];
        for (name, value) in positive {
            check(name, value, "finite and > 0", value > 0.0)?;
        }
        let non_negative = [
            (
                "motor.viscous_friction_nm_s_per_rad",
                m.viscous_friction_nm_s_per_rad,
            ),
            ("drum_inertia_kg_m2", self.drum_inertia_kg_m2),
        ];
        for (name, value) in non_negative {
            check(name, value, "finite and >= 0", value >= 0.0)?;
        }
        let eta = self.gear.efficiency;
        check("gear.efficiency", eta, "in (0, 1]", eta > 0.0 && eta <= 1.0)
    }
}

fn check(
    name: &'static str,
    value: f64,
    requirement: &'static str,
    ok: bool,
) -> Result<(), ActuatorError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ActuatorError::InvalidParameter {
            name,
            requirement,
            value,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn drive(n: f64, eta: f64, j_d: f64) -> Drive {
        Drive {
            gear: Gear {
                ratio: n,
                efficiency: eta,
            },
            drum_inertia_kg_m2: j_d,
            ..Drive::default()
        }
    }

    #[test]
    fn direct_drive_is_eq_42() {
        let d = Drive::default();
        let m = d.motor;
        let c = d.coefficients();
        let r = m.resistance_ohm;
        let c_m = m.torque_constant_nm_per_a;
        assert_eq!(c.g_v, m.rotor_inertia_kg_m2 * r / c_m);
        assert_eq!(
            c.l_v,
            r * m.viscous_friction_nm_s_per_rad / c_m + m.back_emf_v_s_per_rad
        );
        assert_eq!(c.s_v, r / c_m);
        // Numbers of section 6.
        assert_relative_eq!(c.g_v, 1.0550e-4, max_relative = 1e-4);
        assert_relative_eq!(c.l_v, 0.019287, max_relative = 1e-4);
        assert_relative_eq!(c.s_v, 81.152, max_relative = 1e-4);
    }

    #[test]
    fn stall_current_and_no_load_speed() {
        let d = Drive::default();
        let u = d.motor.rated_voltage_v;
        // Stalled: i = u / R, torque C_M i = M / S_v... i.e. S_v M = u.
        assert_relative_eq!(d.current(u, 0.0), 12.0 / 1.55, max_relative = 1e-12);
        let m_stall = u / d.coefficients().s_v;
        assert_relative_eq!(d.acceleration(u, 0.0, m_stall), 0.0, epsilon = 1e-9);
        // No load, steady: u = L_v thetadot, about 622 rad/s.
        let w = u / d.coefficients().l_v;
        assert_relative_eq!(d.acceleration(u, w, 0.0), 0.0, epsilon = 1e-6);
        assert!((600.0..650.0).contains(&w), "no-load speed {w}");
    }

    #[test]
    fn gear_multiplies_torque_and_divides_speed() {
        let (n, eta) = (10.0, 0.8);
        let d = drive(n, eta, 0.0);
        let d1 = Drive::default();
        // Stall torque at the winch grows by N eta.
        let stall = |d: &Drive| 12.0 / d.coefficients().s_v;
        assert_relative_eq!(stall(&d), n * eta * stall(&d1), max_relative = 1e-12);
        // No-load speed at the winch falls by N.
        let speed = |d: &Drive| 12.0 / d.coefficients().l_v;
        assert_relative_eq!(speed(&d), speed(&d1) / n, max_relative = 1e-12);
    }

    #[test]
    fn voltage_and_acceleration_are_inverse() {
        let d = drive(3.0, 0.9, 2e-5);
        let u = d.voltage(40.0, -7.0, 0.05);
        assert_relative_eq!(d.acceleration(u, -7.0, 0.05), 40.0, max_relative = 1e-12);
    }

    #[test]
    fn validate_names_the_field() {
        let mut d = Drive::default();
        assert_eq!(d.validate(), Ok(()));
        d.motor.resistance_ohm = -1.0;
        assert_eq!(
            d.validate().unwrap_err().to_string(),
            "motor.resistance_ohm must be finite and > 0, got -1"
        );
        let mut d = Drive::default();
        d.gear.efficiency = 1.2;
        assert_eq!(
            d.validate().unwrap_err().to_string(),
            "gear.efficiency must be in (0, 1], got 1.2"
        );
        let d = drive(1.0, 1.0, f64::NAN);
        assert!(d
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("drum_inertia_kg_m2"));
        let mut d = Drive::default();
        d.motor.viscous_friction_nm_s_per_rad = 0.0;
        assert_eq!(d.validate(), Ok(()));
        d.gear.ratio = f64::INFINITY;
        assert!(d
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("gear.ratio"));
    }

    proptest! {
        /// `u i = R i^2 + B_C (N w)^2 + gear loss + d/dt(kinetic) + M w`
        /// along eq. (42), with any gear, efficiency and drum.
        #[test]
        fn power_balance_closes(
            n in 0.1f64..50.0,
            eta in 0.3f64..=1.0,
            j_d in 0.0f64..1e-3,
            c_e in 0.01f64..0.05,
            w in -500.0f64..500.0,
            wdot in -1e4f64..1e4,
            m_load in -2.0f64..2.0,
        ) {
            let mut d = drive(n, eta, j_d);
            d.motor.back_emf_v_s_per_rad = c_e;
            let u = d.voltage(wdot, w, m_load);
            let p = d.power(u, w, wdot, m_load);
            let scale = p.electrical.abs() + p.resistive + p.friction + p.gear_loss.abs()
                + p.kinetic_rate.abs() + p.load.abs() + p.conversion.abs();
            prop_assume!(scale > 1e-12);
            prop_assert!(p.residual().abs() <= 1e-12 * scale,
                "residual {} of scale {}", p.residual(), scale);
            if eta == 1.0 {
                prop_assert_eq!(p.gear_loss, 0.0);
            }
        }

        /// The current from the voltage satisfies the motor-shaft torque
        /// balance `(J_r + J_d/(N^2 eta)) N thetaddot = C_M i - B_C N
        /// thetadot - M/(N eta)`.
        #[test]
        fn current_satisfies_torque_balance(
            n in 0.1f64..50.0,
            eta in 0.3f64..=1.0,
            j_d in 0.0f64..1e-3,
            w in -500.0f64..500.0,
            wdot in -1e4f64..1e4,
            m_load in -2.0f64..2.0,
        ) {
            let d = drive(n, eta, j_d);
            let m = d.motor;
            let i = d.current(d.voltage(wdot, w, m_load), w);
            let j_eff_motor = m.rotor_inertia_kg_m2 + j_d / (n * n * eta);
            let lhs = j_eff_motor * n * wdot;
            let terms = [
                m.torque_constant_nm_per_a * i,
                -m.viscous_friction_nm_s_per_rad * n * w,
                -m_load / (n * eta),
            ];
            let rhs: f64 = terms.iter().sum();
            let scale = lhs.abs() + terms.iter().map(|t| t.abs()).sum::<f64>();
            prop_assert!((lhs - rhs).abs() <= 1e-12 * scale, "{lhs} vs {rhs}");
        }
    }
}
