//! [`Scenario::build`]: the one place that turns a scenario into a
//! [`Model`]: geometry, winches, drives, controller, trajectory and
//! integrator, each checked.

use super::*;
use cprrm::actuator::{DcMotor, Drive, Gear};
use cprrm::dynamics::{CableModel, Carrier, Dynamics, ElasticCable, Formulation, LiteralMap};
use cprrm::geometry::{Geometry, Route, DOF_3T};
use cprrm::integrate::{DpOptions, Method};
use cprrm::kinematics::{Kinematics, KinematicsError};
use cprrm::platform::{self as pf, PlatformError, Pose};
use cprrm::sim::RigidState;
use cprrm::sim::{Model, PlatformBody, Sample, Start};
use cprrm::task::{OrientationProfile, RigidBody};
use cprrm::trajectory::Trajectory;
use cprrm::winch::{MultiLayerDrum, SingleLayerDrum, TwoCylinderWinch, Winch, WinchError};
use nalgebra::Vector3;
use serde::Serialize;
use std::sync::Arc;

impl Scenario {
    /// The obstacles of `[[obstacle]]`, checked: each key named with its
    /// table number in an error (`obstacle[2].size_m`).
    pub fn obstacles(&self) -> Result<Vec<cprrm::interference::Obstacle>, ScenarioError> {
        use cprrm::interference::Obstacle;
        self.obstacle
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let key = |k: &str| format!("obstacle[{}].{k}", i + 1);
                let name = o
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("obstacle {}", i + 1));
                let need = |k: &str, v: Option<[f64; 3]>| {
                    let v = v.ok_or_else(|| {
                        invalid(key(k), format!("is required for shape = {:?}", o.shape))
                    })?;
                    finite_all(&key(k), &v)?;
                    Ok::<_, ScenarioError>(v)
                };
                let refuse = |k: &str, given: bool| {
                    if given {
                        Err(invalid(
                            key(k),
                            format!("does not apply to shape = {:?}", o.shape),
                        ))
                    } else {
                        Ok(())
                    }
                };
                match o.shape.as_str() {
                    "box" => {
                        refuse("from_m", o.from_m.is_some())?;
                        refuse("to_m", o.to_m.is_some())?;
                        refuse("radius_m", o.radius_m.is_some())?;
                        let center_m = need("center_m", o.center_m)?;
                        let size_m = need("size_m", o.size_m)?;
                        for (axis, v) in ["x", "y", "z"].iter().zip(size_m) {
                            if !(v > 0.0) {
                                return Err(invalid(
                                    key("size_m"),
                                    format!("{axis} = {} m must be > 0", num(v)),
                                ));
                            }
                        }
                        Ok(Obstacle::Box {
                            name,
                            center_m,
                            size_m,
                        })
                    }
                    "cylinder" => {
                        refuse("center_m", o.center_m.is_some())?;
                        refuse("size_m", o.size_m.is_some())?;
                        let from_m = need("from_m", o.from_m)?;
                        let to_m = need("to_m", o.to_m)?;
                        let radius_m = o.radius_m.ok_or_else(|| {
                            invalid(key("radius_m"), "is required for shape = \"cylinder\"")
                        })?;
                        positive(&key("radius_m"), radius_m)?;
                        let len = (0..3)
                            .map(|j| (to_m[j] - from_m[j]).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        if !(len > 0.0) {
                            return Err(invalid(
                                key("to_m"),
                                format!(
                                    "= {} m equals from_m: the cylinder has no length",
                                    nums(&to_m)
                                ),
                            ));
                        }
                        Ok(Obstacle::Cylinder {
                            name,
                            from_m,
                            to_m,
                            radius_m,
                        })
                    }
                    other => Err(invalid(
                        key("shape"),
                        format!("must be \"box\" or \"cylinder\", got {other:?}"),
                    )),
                }
            })
            .collect()
    }

    /// The interference settings: `[interference]` and `[[obstacle]]`,
    /// checked; the platform's hull is checked for `3R3T`.
    pub fn interference_spec(
        &self,
    ) -> Result<cprrm::interference::InterferenceSpec, ScenarioError> {
        non_negative("interference.clearance_m", self.interference.clearance_m)?;
        Ok(cprrm::interference::InterferenceSpec {
            clearance_m: self.interference.clearance_m,
            obstacles: self.obstacles()?,
            platform: self.robot.pattern == PatternKind::R3T3,
        })
    }
}

impl Scenario {
    /// Upper estimate of the memory a recorded run takes \[bytes\]:
    /// `(duration_s / output_interval_s + 1) * size_of::<Sample>()`, rounded
    /// up; saturates at `u64::MAX` (and is 0 for non-finite inputs).
    pub fn estimated_trace_bytes(&self) -> u64 {
        let sim = &self.simulation;
        // A hair below the quotient, so that 6.3 / 0.001 = 6299.99.. and
        // 6300.00..1 both count 6300 intervals, as the output grid does.
        let samples = (sim.duration_s / sim.output_interval_s - 1e-9)
            .ceil()
            .max(0.0)
            + 1.0;
        // `as` saturates (and maps NaN to 0).
        (samples * std::mem::size_of::<Sample>() as f64) as u64
    }

    /// A reach error of the path, rounded, with the initial wound length
    /// that would fit the whole path (sampled at the reach points) when
    /// one does: shifting a drum's initial wound length by `d` shifts the
    /// taken-up length `w + lw` it needs at every point by about `d`.
    pub(crate) fn reach_text(
        &self,
        e: &KinematicsError,
        kin: &Kinematics,
        trajectory: &dyn Trajectory,
    ) -> String {
        let KinematicsError::Winch { winch, source } = e else {
            return e.to_string();
        };
        let text = format!("winch {winch}: {}", winch_text(source));
        let WinchError::LengthOutOfRange { min, max, .. } = source else {
            return text;
        };
        let i = winch - 1;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..=REACH_SAMPLES {
            let p = trajectory.point_at_fraction(k as f64 / REACH_SAMPLES as f64);
            let need = kin.lengths[i] - kin.geometry.rho(&p)[i];
            lo = lo.min(need);
            hi = hi.max(need);
        }
        let key = if self.cable.is_empty() {
            format!("winch[{winch}].initial_wound_m")
        } else {
            format!("cable[{winch}].initial_wound_m")
        };
        let wound = self.initial_wound(i);
        let (d_lo, d_hi) = (min - lo, max - hi);
        if !(d_lo.is_finite() && d_hi.is_finite()) {
            return text;
        }
        if d_lo > d_hi {
            return format!(
                "{text}; no {key} fits the whole path: it needs {} mm more cable than the drum's range",
                sig5((d_lo - d_hi) * 1e3)
            );
        }
        // The smallest change, kept 1 mm (or a quarter of the slack)
        // inside the range.
        let margin = (0.25 * (d_hi - d_lo)).min(1e-3);
        let d = 0.0f64.max(d_lo + margin).min(d_hi - margin);
        format!(
            "{text}; {key} = {} m (now {}) would fit the whole path",
            sig5(wound + d),
            sig5(wound)
        )
    }

    /// Number of cables: the `[[cable]]` tables, or 3 for the CPRRM.
    pub fn n_cables(&self) -> usize {
        if self.cable.is_empty() {
            3
        } else {
            self.cable.len()
        }
    }

    /// The `[[winch]]` table of cable `i` (0-based): its own, or the one
    /// shared by all.
    pub(crate) fn winch_table(&self, i: usize) -> usize {
        if self.winch.len() == 1 {
            0
        } else {
            i
        }
    }

    /// The drums, one per cable, checked. Needs only the `[[winch]]` (and
    /// `[[cable]]`) tables, so that a file holding only those (and `name`)
    /// serves the `cprrm winch` command.
    ///
    /// Checks: three tables for the CPRRM, one or one per cable otherwise;
    /// `r0_m` and `cable_diameter_m` finite and positive; `guide_point_m`
    /// finite and outside the full drum; `layers` in range;
    /// `initial_wound_m` finite, positive and within the drum's capacity.
    pub fn winch_models(&self) -> Result<Vec<Arc<dyn Winch>>, ScenarioError> {
        let n = self.n_cables();
        if self.cable.is_empty() && self.winch.len() != 3 {
            return Err(invalid(
                "winch",
                format!(
                    "must have exactly 3 [[winch]] tables (winch i drives cable i), got {}",
                    self.winch.len()
                ),
            ));
        }
        if !self.cable.is_empty() && self.winch.len() != 1 && self.winch.len() != n {
            return Err(invalid(
                "winch",
                format!(
                    "must have 1 [[winch]] table (shared by all cables) or one per [[cable]] ({n}), got {}",
                    self.winch.len()
                ),
            ));
        }
        (0..n).map(|i| self.winch_model(i)).collect()
    }

    /// Drum of cable `i` (0-based) with its initial wound length checked.
    pub(crate) fn winch_model(&self, i: usize) -> Result<Arc<dyn Winch>, ScenarioError> {
        let w = &self.winch[self.winch_table(i)];
        let n = self.winch_table(i) + 1;
        let key = |k: &str| {
            if k == "initial_wound_m"
                && self
                    .cable
                    .get(i)
                    .is_some_and(|c| c.initial_wound_m.is_some())
            {
                format!("cable[{}].{k}", i + 1)
            } else {
                format!("winch[{n}].{k}")
            }
        };
        positive(&key("r0_m"), w.r0_m)?;
        positive(&key("cable_diameter_m"), w.cable_diameter_m)?;
        finite_all(&key("guide_point_m"), &w.guide_point_m)?;
        if w.layers == 0 {
            return Err(invalid(key("layers"), "must be >= 1, got 0"));
        }
        let wound = positive(&key("initial_wound_m"), self.initial_wound(i))?;
        let drum: Arc<dyn Winch> = match w.kind {
            WinchKind::TwoCylinder => Arc::new(
                TwoCylinderWinch::new(w.r0_m, w.cable_diameter_m, w.guide_point_m, w.layers)
                    .map_err(|e| winch_error(n, e))?,
            ),
            WinchKind::MultiLayer => Arc::new(
                MultiLayerDrum::new(w.r0_m, w.cable_diameter_m, w.guide_point_m, w.layers)
                    .map_err(|e| winch_error(n, e))?,
            ),
            WinchKind::SingleLayer => Arc::new(
                SingleLayerDrum::new(w.r0_m, w.guide_point_m, w.layers)
                    .map_err(|e| winch_error(n, e))?,
            ),
        };
        let capacity = drum
            .eval(drum.theta_max())
            .map_err(|e| winch_error(n, e))?
            .s;
        if wound > capacity {
            return Err(invalid(
                key("initial_wound_m"),
                format!(
                    "must be <= the drum's capacity {capacity:.6} m ({} layers), got {}",
                    w.layers,
                    num(wound)
                ),
            ));
        }
        Ok(drum)
    }

    /// `initial_wound_m` of cable `i` (0-based), with its default.
    pub(crate) fn initial_wound(&self, i: usize) -> f64 {
        self.cable
            .get(i)
            .and_then(|c| c.initial_wound_m)
            .or(self.winch[self.winch_table(i)].initial_wound_m)
            .unwrap_or(PAPER_INITIAL_WOUND_M[i.min(2)])
    }

    /// The frame: the CPRRM box and routes, or the `[[cable]]` routes in the
    /// box. Checks the pattern, finiteness and the cable count.
    pub(crate) fn geometry(&self) -> Result<Geometry, ScenarioError> {
        let ws = &self.workspace;
        positive("workspace.d_m", ws.d_m)?;
        positive("workspace.s_m", ws.s_m)?;
        positive("workspace.v_m", ws.v_m)?;
        if self.robot.pattern == PatternKind::R3T3 {
            return Ok(self.platform_robot()?.kin.geometry);
        }
        self.check_point_mass_keys()?;
        if self.cable.is_empty() {
            return Geometry::cprrm(ws.d_m, ws.s_m, ws.v_m)
                .map_err(|e| invalid("workspace", e.to_string()));
        }
        if self.cable.len() < DOF_3T {
            return Err(invalid(
                "cable",
                format!(
                    "has {} [[cable]] tables, fewer than the {DOF_3T} degrees of freedom of a 3T (point-mass) carrier; a cable robot needs at least as many cables as degrees of freedom",
                    self.cable.len()
                ),
            ));
        }
        let routes = self.routes()?;
        let lower = Vector3::new(0.0, 0.0, -ws.v_m);
        let upper = Vector3::new(ws.d_m, ws.s_m, 0.0);
        Geometry::general(routes, lower, upper, DOF_3T).map_err(|e| invalid("cable", e.to_string()))
    }

    /// The `[[cable]]` routes, checked: an anchor each, finite points.
    pub(crate) fn routes(&self) -> Result<Vec<Route>, ScenarioError> {
        let mut routes = Vec::with_capacity(self.cable.len());
        for (i, c) in self.cable.iter().enumerate() {
            let key = |k: &str| format!("cable[{}].{k}", i + 1);
            let anchor = c.anchor_m.ok_or_else(|| {
                invalid(
                    key("anchor_m"),
                    "is required (the frame anchor [x, y, z] in m)",
                )
            })?;
            finite_all(&key("anchor_m"), &anchor)?;
            if let Some(e) = c.ring_end_m {
                finite_all(&key("ring_end_m"), &e)?;
            }
            let b = c.attachment_m.unwrap_or([0.0; 3]);
            finite_all(&key("attachment_m"), &b)?;
            routes.push(Route {
                anchor_m: Vector3::from(anchor),
                ring_end_m: c.ring_end_m.map(Vector3::from),
                attachment_m: Vector3::from(b),
            });
        }
        Ok(routes)
    }

    /// Tension limits `(lo, hi)` \[N\] per cable, checked: finite,
    /// `0 <= lo <= hi`.
    pub fn tension_limits(&self) -> Result<Vec<(f64, f64)>, ScenarioError> {
        let t = &self.tension;
        non_negative("tension.min_n", t.min_n)?;
        finite("tension.max_n", t.max_n)?;
        if t.min_n > t.max_n {
            return Err(invalid(
                "tension.min_n",
                format!(
                    "= {} N must be <= tension.max_n = {} N",
                    num(t.min_n),
                    num(t.max_n)
                ),
            ));
        }
        (0..self.n_cables())
            .map(|i| {
                let c = self.cable.get(i);
                let lo = c.and_then(|c| c.tension_min_n).unwrap_or(t.min_n);
                let hi = c.and_then(|c| c.tension_max_n).unwrap_or(t.max_n);
                let key = |k: &str| format!("cable[{}].{k}", i + 1);
                non_negative(&key("tension_min_n"), lo)?;
                finite(&key("tension_max_n"), hi)?;
                if lo > hi {
                    return Err(invalid(
                        key("tension_min_n"),
                        format!(
                            "= {} N must be <= the cable's largest tension {} N (tension limits with lo > hi)",
                            num(lo),
                            num(hi)
                        ),
                    ));
                }
                Ok((lo, hi))
            })
            .collect()
    }

    /// The `[motor]` and `[gear]` sections of cable `i` (0-based): the
    /// shared ones with the cable's overrides merged in.
    pub(crate) fn drive_sections(
        &self,
        i: usize,
    ) -> Result<(MotorSection, GearSection), ScenarioError> {
        let Some(c) = self.cable.get(i) else {
            return Ok((self.motor, self.gear));
        };
        fn merged<T: Serialize + serde::de::DeserializeOwned>(
            base: &T,
            over: &Option<toml::Table>,
            key: &str,
        ) -> Result<T, ScenarioError> {
            let Some(over) = over else {
                // The shared section, unchanged.
                return toml::Table::try_from(base)
                    .ok()
                    .and_then(|t| toml::Value::Table(t).try_into().ok())
                    .ok_or_else(|| invalid(key, "cannot be read"));
            };
            let mut t = toml::Table::try_from(base).map_err(|e| invalid(key, e.to_string()))?;
            for (k, v) in over {
                t.insert(k.clone(), v.clone());
            }
            toml::Value::Table(t)
                .try_into()
                .map_err(|e: toml::de::Error| invalid(key, one_line(e.message())))
        }
        let n = i + 1;
        Ok((
            merged(&self.motor, &c.motor, &format!("cable[{n}].motor"))?,
            merged(&self.gear, &c.gear, &format!("cable[{n}].gear"))?,
        ))
    }

    /// The drive of cable `i` (0-based), checked; errors name the shared
    /// key (`motor.resistance_ohm`) or the cable's override
    /// (`cable[2].motor.resistance_ohm`).
    pub(crate) fn drive(&self, i: usize) -> Result<Drive, ScenarioError> {
        let (m, g) = self.drive_sections(i)?;
        let over = |sec: &str, k: &str| -> String {
            let c = self.cable.get(i);
            let has = match sec {
                "motor" => c
                    .and_then(|c| c.motor.as_ref())
                    .is_some_and(|t| t.contains_key(k)),
                _ => c
                    .and_then(|c| c.gear.as_ref())
                    .is_some_and(|t| t.contains_key(k)),
            };
            if has {
                format!("cable[{}].{sec}.{k}", i + 1)
            } else {
                format!("{sec}.{k}")
            }
        };
        let motor = DcMotor {
            resistance_ohm: positive(&over("motor", "resistance_ohm"), m.resistance_ohm)?,
            torque_constant_nm_per_a: positive(
                &over("motor", "torque_constant_nm_per_a"),
                m.torque_constant_nm_per_a,
            )?,
            back_emf_v_s_per_rad: positive(
                &over("motor", "back_emf_v_s_per_rad"),
                m.back_emf_v_s_per_rad,
            )?,
            rotor_inertia_kg_m2: positive(
                &over("motor", "rotor_inertia_kg_m2"),
                m.rotor_inertia_kg_m2,
            )?,
            viscous_friction_nm_s_per_rad: non_negative(
                &over("motor", "viscous_friction_nm_s_per_rad"),
                m.viscous_friction_nm_s_per_rad,
            )?,
            rated_voltage_v: positive(&over("motor", "rated_voltage_v"), m.rated_voltage_v)?,
            rated_current_a: positive(&over("motor", "rated_current_a"), m.rated_current_a)?,
            rated_speed_rad_per_s: positive(
                &over("motor", "rated_speed_rad_per_s"),
                m.rated_speed_rad_per_s,
            )?,
            rated_continuous_current_a: m
                .rated_continuous_current_a
                .map(|a| positive(&over("motor", "rated_continuous_current_a"), a))
                .transpose()?,
        };
        positive(&over("gear", "ratio"), g.ratio)?;
        let eta = finite(&over("gear", "efficiency"), g.efficiency)?;
        if !(eta > 0.0 && eta <= 1.0) {
            return Err(invalid(
                over("gear", "efficiency"),
                format!("must be in (0, 1], got {}", num(eta)),
            ));
        }
        non_negative(&over("gear", "drum_inertia_kg_m2"), g.drum_inertia_kg_m2)?;
        for (sec, k, v, (lo, hi)) in [
            ("motor", "resistance_ohm", motor.resistance_ohm, (1e-6, 1e6)),
            (
                "motor",
                "torque_constant_nm_per_a",
                motor.torque_constant_nm_per_a,
                (1e-6, 1e3),
            ),
            (
                "motor",
                "back_emf_v_s_per_rad",
                motor.back_emf_v_s_per_rad,
                (1e-6, 1e3),
            ),
            (
                "motor",
                "rotor_inertia_kg_m2",
                motor.rotor_inertia_kg_m2,
                (1e-12, 1e3),
            ),
            (
                "motor",
                "viscous_friction_nm_s_per_rad",
                motor.viscous_friction_nm_s_per_rad,
                (0.0, 1e6),
            ),
            (
                "motor",
                "rated_voltage_v",
                motor.rated_voltage_v,
                (1e-3, 1e6),
            ),
            (
                "motor",
                "rated_current_a",
                motor.rated_current_a,
                (1e-6, 1e6),
            ),
            (
                "motor",
                "rated_speed_rad_per_s",
                motor.rated_speed_rad_per_s,
                (1e-3, 1e7),
            ),
            ("gear", "ratio", g.ratio, (1e-3, 1e5)),
            ("gear", "efficiency", g.efficiency, (0.01, 1.0)),
            (
                "gear",
                "drum_inertia_kg_m2",
                g.drum_inertia_kg_m2,
                (0.0, 1e6),
            ),
        ] {
            plausible(&over(sec, k), v, lo, hi)?;
        }
        let drive = Drive {
            motor,
            gear: Gear {
                ratio: g.ratio,
                efficiency: g.efficiency,
            },
            drum_inertia_kg_m2: g.drum_inertia_kg_m2,
        };
        drive.validate().map_err(actuator_error)?;
        Ok(drive)
    }

    /// The controller of `[controller]` for `n` cables with the voltage
    /// clamp defaulting to `rated` \[V\], and its sampling. Checks the gains
    /// (values and count), the task gains, the control period (> 0 when
    /// given) and the voltage resolution.
    #[allow(clippy::type_complexity)]
    pub fn controller_model(
        &self,
        n: usize,
        rated: f64,
    ) -> Result<
        (
            Arc<dyn cprrm::control::Controller>,
            Option<cprrm::control::SampledData>,
        ),
        ScenarioError,
    > {
        use cprrm::control::{ComputedTorque, PidFeedforward, PidGains, TaskGains};
        let c = &self.controller;
        let u_max = match c.u_max_v {
            Some(u) => positive("controller.u_max_v", u)?,
            None => rated,
        };
        let (kp, ki, kd) = (c.kp.values(), c.ki.values(), c.kd.values());
        for (key, v) in [
            ("controller.kp", &kp),
            ("controller.ki", &ki),
            ("controller.kd", &kd),
        ] {
            if v.len() != 1 && v.len() != n {
                return Err(invalid(
                    key,
                    format!(
                        "has {} values, but the robot has {n} cables: give one value for all cables or one per cable",
                        v.len()
                    ),
                ));
            }
            for x in v {
                if key == "controller.kp" {
                    positive(key, *x)?;
                } else {
                    non_negative(key, *x)?;
                }
            }
        }
        let m = kp.len().max(ki.len()).max(kd.len());
        let pick = |v: &Vec<f64>, i: usize| if v.len() == 1 { v[0] } else { v[i] };
        let pid = cprrm::control::Pid {
            gains: (0..m)
                .map(|i| PidGains {
                    kp: pick(&kp, i),
                    ki: pick(&ki, i),
                    kd: pick(&kd, i),
                })
                .collect(),
            u_max,
        };
        pid.validate().map_err(control_error)?;
        pid.check_count(n).map_err(control_error)?;
        let limits = self.tension_limits()?;
        let limits = cprrm::tension::TensionLimits::new(
            limits.iter().map(|l| l.0).collect::<Vec<_>>().into(),
            limits.iter().map(|l| l.1).collect::<Vec<_>>().into(),
        )
        .map_err(|e| invalid("tension", e.to_string()))?;
        let method = c.tension_method.method();
        let controller: Arc<dyn cprrm::control::Controller> = match c.kind {
            ControllerKind::Pid => Arc::new(pid),
            ControllerKind::PidFeedforward => Arc::new(PidFeedforward {
                pid,
                method,
                limits,
            }),
            ControllerKind::ComputedTorque => Arc::new(ComputedTorque {
                gains: TaskGains {
                    kp_per_s2: positive("controller.kp_task_per_s2", c.kp_task_per_s2)?,
                    kd_per_s: non_negative("controller.kd_task_per_s", c.kd_task_per_s)?,
                    ki_per_s3: non_negative("controller.ki_task_per_s3", c.ki_task_per_s3)?,
                },
                method,
                limits,
                u_max,
                dof: geometry_dof(self.robot.pattern == PatternKind::R3T3),
            }),
        };
        let sampling = match c.period_s {
            None => None,
            Some(h) => {
                let h = finite("controller.period_s", h)?;
                if !(h > 0.0) {
                    return Err(invalid(
                        "controller.period_s",
                        format!("must be > 0 (omit it for continuous time), got {}", num(h)),
                    ));
                }
                if h > self.simulation.duration_s {
                    return Err(invalid(
                        "controller.period_s",
                        format!(
                            "= {} s is longer than simulation.duration_s = {} s",
                            num(h),
                            num(self.simulation.duration_s)
                        ),
                    ));
                }
                Some(cprrm::control::SampledData {
                    period_s: h,
                    encoder_counts_per_turn: c.encoder_counts_per_turn,
                    voltage_resolution_v: non_negative(
                        "controller.voltage_resolution_v",
                        c.voltage_resolution_v,
                    )?,
                    delay: c.delay,
                })
            }
        };
        Ok((controller, sampling))
    }

    /// Check every value and build the simulation model. This is the only
    /// place a scenario is validated; the first problem found (in the order
    /// of the file) is returned, naming its key, e.g.
    /// `winch[2].cable_diameter_m must be > 0, got -0.001`.
    ///
    /// Checks, besides the per-key ranges documented on each field:
    /// finiteness everywhere (TOML allows `nan` and `inf`); exactly three
    /// winches and initial wound lengths within the drums
    /// ([`Scenario::winch_models`]); the trajectory's data points and sampled
    /// path points inside the box and reachable by the drums; `model.cable = "elastic"` not combined with
    /// `model.formulation = "paper"`; `output_interval_s <= duration_s`; and
    /// the trace estimate ([`Scenario::estimated_trace_bytes`]) within
    /// `simulation.max_trace_mib`.
    pub fn build(&self) -> Result<Model, ScenarioError> {
        // [workspace], [robot], [[cable]]; [platform] for a 6-DOF robot
        let ws = &self.workspace;
        let robot = match self.robot.pattern {
            PatternKind::R3T3 => Some(self.platform_robot()?),
            PatternKind::T3 => None,
        };
        let geometry = match &robot {
            Some(r) => r.kin.geometry.clone(),
            None => self.geometry()?,
        };
        let n = geometry.n();
        let is_cprrm = geometry.is_cprrm();
        let limits = self.tension_limits()?;

        // [carrier] (a platform's mass and gravity are [platform]'s)
        let carrier = match &robot {
            Some(r) => Carrier {
                mass_kg: r.platform.mass_kg(),
                gravity_m_per_s2: r.gravity_m_per_s2,
            },
            None => Carrier {
                mass_kg: plausible(
                    "carrier.mass_kg",
                    positive("carrier.mass_kg", self.carrier.mass_kg)?,
                    1e-6,
                    1e6,
                )?,
                gravity_m_per_s2: plausible(
                    "carrier.gravity_m_per_s2",
                    non_negative("carrier.gravity_m_per_s2", self.carrier.gravity_m_per_s2)?,
                    0.0,
                    1e3,
                )?,
            },
        };

        // [[winch]]
        let winches = self.winch_models()?;

        // [motor], [gear], with the per-cable overrides
        let drives = (0..n)
            .map(|i| self.drive(i))
            .collect::<Result<Vec<_>, _>>()?;
        let rated = drives
            .iter()
            .map(|d| d.motor.rated_voltage_v)
            .fold(f64::INFINITY, f64::min);

        // [controller]
        let (controller, sampling) = self.controller_model(n, rated)?;

        // [trajectory]
        let BuiltTrajectory {
            trajectory,
            start,
            is_line,
        } = build_trajectory(&self.trajectory, ws, &geometry)?;

        // [model]
        let md = &self.model;
        let formulation = md.formulation;
        let lm = &md.literal_map;
        non_negative("model.literal_map.eps_m_per_s", lm.eps_m_per_s)?;
        let cond_max = finite("model.literal_map.cond_max", lm.cond_max)?;
        if cond_max < 1.0 {
            return Err(invalid(
                "model.literal_map.cond_max",
                format!(
                    "must be >= 1 (a condition number is never below 1), got {}",
                    num(cond_max)
                ),
            ));
        }
        let literal = LiteralMap {
            pd_source: lm.pd_source,
            eps_m_per_s: lm.eps_m_per_s,
            cond_max,
        };
        let el = &md.elastic;
        let elastic = ElasticCable {
            ea_n: plausible(
                "model.elastic.ea_n",
                positive("model.elastic.ea_n", el.ea_n)?,
                1e-3,
                1e12,
            )?,
            damping_time_s: non_negative("model.elastic.damping_time_s", el.damping_time_s)?,
        };
        if formulation == Formulation::Paper && !geometry.is_cprrm() {
            return Err(invalid(
                "model.formulation",
                format!(
                    "= \"paper\" (the literal eq. (41) torque map) is defined only for the paper's 3-cable CPRRM; this robot has {n} [[cable]] tables: use \"exact\" or \"paper-vw\""
                ),
            ));
        }
        if md.rigid_state == RigidState::WinchAngles && n != 3 {
            return Err(invalid(
                "model.rigid_state",
                format!("= \"winch-angles\" needs exactly 3 cables (a square A), this robot has {n}: use \"carrier\" or \"auto\""),
            ));
        }
        if md.rigid_state == RigidState::Carrier && formulation == Formulation::Paper {
            return Err(invalid(
                "model.rigid_state",
                "= \"carrier\" cannot be combined with model.formulation = \"paper\": the literal eq. (41) map is written in winch angles; use \"winch-angles\" or \"auto\"",
            ));
        }
        let cable = match md.cable {
            CableKind::Rigid => CableModel::Rigid,
            CableKind::Elastic if formulation == Formulation::Paper => {
                return Err(invalid(
                    "model.cable",
                    "= \"elastic\" cannot be combined with model.formulation = \"paper\": \
                     the literal eq. (41) map needs rigid cables; use formulation \"exact\" or \"paper-vw\"",
                ))
            }
            CableKind::Elastic => CableModel::Elastic(elastic),
        };

        // [simulation]
        let sim = &self.simulation;
        let duration = positive("simulation.duration_s", sim.duration_s)?;
        let interval = positive("simulation.output_interval_s", sim.output_interval_s)?;
        if interval > duration {
            return Err(invalid(
                "simulation.output_interval_s",
                format!(
                    "must be <= simulation.duration_s = {} s, got {}",
                    num(duration),
                    num(interval)
                ),
            ));
        }
        let rk4_step = positive("simulation.rk4_step_s", sim.rk4_step_s)?;
        let rk4_steps = duration / rk4_step;
        if sim.method == MethodKind::Rk4 && rk4_steps > MAX_RK4_STEPS {
            return Err(invalid(
                "simulation.rk4_step_s",
                format!(
                    "= {} s over simulation.duration_s = {} s means {:.3e} rk4 steps, more than the limit of {:e}: raise rk4_step_s to at least {} s (or use method = \"dopri5\")",
                    num(rk4_step),
                    num(duration),
                    rk4_steps,
                    MAX_RK4_STEPS,
                    num(duration / MAX_RK4_STEPS)
                ),
            ));
        }
        let rtol = positive("simulation.rtol", sim.rtol)?;
        let atol = positive("simulation.atol", sim.atol)?;
        let max_step = positive("simulation.max_step_s", sim.max_step_s)?;
        let h_min = DpOptions::default().h_min;
        if max_step < h_min {
            return Err(invalid(
                "simulation.max_step_s",
                format!(
                    "must be >= the integrator's smallest step {} s, got {}",
                    num(h_min),
                    num(max_step)
                ),
            ));
        }
        let tracking_limit = positive("simulation.tracking_limit_m", sim.tracking_limit_m)?;
        if sim.max_steps == 0 {
            return Err(invalid("simulation.max_steps", "must be >= 1, got 0"));
        }
        if sim.max_trace_mib == 0 {
            return Err(invalid("simulation.max_trace_mib", "must be >= 1, got 0"));
        }
        let bytes = self.estimated_trace_bytes();
        if bytes > sim.max_trace_mib.saturating_mul(1 << 20) {
            return Err(invalid(
                "simulation.duration_s",
                format!(
                    "= {} s at simulation.output_interval_s = {} s needs a trace of about {:.0} MiB, \
                     more than simulation.max_trace_mib = {}",
                    num(duration),
                    num(interval),
                    bytes as f64 / (1u64 << 20) as f64,
                    sim.max_trace_mib
                ),
            ));
        }
        let method = match sim.method {
            MethodKind::Rk4 => Method::Rk4 { h: rk4_step },
            MethodKind::Dopri5 => Method::DormandPrince(DpOptions {
                rtol,
                atol,
                h_max: max_step,
                max_steps: usize::try_from(sim.max_steps).unwrap_or(usize::MAX),
                ..DpOptions::default()
            }),
        };

        // Calibration and reach.
        let wound0: Vec<f64> = (0..n).map(|i| self.initial_wound(i)).collect();
        let platform = match &robot {
            Some(r) => {
                let sec = self.platform.as_ref().expect("checked by platform_robot");
                let q0 = pf::rotation_from_angles(sec.orientation_rad);
                let orientation = match sec.orientation_end_rad {
                    None => OrientationProfile::Constant(q0),
                    Some(end) => {
                        finite_all("platform.orientation_end_rad", &end)?;
                        OrientationProfile::slerp(q0, pf::rotation_from_angles(end))
                    }
                };
                let limit = positive("simulation.tracking_limit_rad", sim.tracking_limit_rad)?;
                Some(PlatformBody {
                    body: RigidBody {
                        platform: r.platform.clone(),
                        gravity_m_per_s2: r.gravity_m_per_s2,
                    },
                    orientation,
                    tracking_limit_rad: limit,
                })
            }
            None => None,
        };
        let kin_error = |e: KinematicsError| match e {
            KinematicsError::Winch { winch, source } => invalid(
                if self.cable.is_empty() {
                    format!("winch[{winch}].initial_wound_m")
                } else {
                    format!("cable[{winch}].initial_wound_m")
                },
                format!("is invalid: {}", winch_text(&source)),
            ),
            other => invalid(
                "trajectory.start_m",
                format!("cannot be the initial pose: {other}"),
            ),
        };
        let (kin, theta0) = match &platform {
            Some(pb) => {
                let pose0 = Pose::new(start, pb.orientation.start());
                pf::check_regular(&geometry, &pose0).map_err(|e| {
                    invalid(
                        "trajectory.start_m",
                        format!(
                            "= {} m cannot be the initial pose: {e}",
                            nums(start.as_slice())
                        ),
                    )
                })?;
                pf::calibrate(geometry, winches, formulation.accounting(), &pose0, &wound0)
                    .map_err(|e| match e {
                        PlatformError::Kinematics(k) => kin_error(k),
                        other => invalid(
                            "trajectory.start_m",
                            format!("cannot be the initial pose: {other}"),
                        ),
                    })?
            }
            None => {
                Kinematics::calibrate(geometry, winches, formulation.accounting(), &start, &wound0)
                    .map_err(kin_error)?
            }
        };
        for k in 0..=REACH_SAMPLES {
            let f = k as f64 / REACH_SAMPLES as f64;
            let p = trajectory.point_at_fraction(f);
            let reach = match &platform {
                Some(pb) => {
                    let pose = Pose::new(p, pb.orientation.eval(f, 0.0, 0.0).q);
                    kin.check_box(&p)
                        .and_then(|()| kin.angles_for_free_lengths(&pf::rho(&kin.geometry, &pose)))
                }
                None => kin.ik(&p),
            };
            if let Err(e) = reach {
                let at = nums(p.as_slice());
                let e = self.reach_text(&e, &kin, trajectory.as_ref());
                return Err(if k == REACH_SAMPLES && is_line {
                    invalid(
                        "trajectory.end_m",
                        format!("= {at} m is out of the drums' reach: {e}"),
                    )
                } else {
                    invalid(
                        "trajectory",
                        format!(
                            "leaves the drums' reach at {at} m ({:.0}% along the {}): {e}",
                            100.0 * f,
                            if is_line { "line" } else { "path" }
                        ),
                    )
                });
            }
        }

        let start_rule = match sim.start.unwrap_or(if is_cprrm {
            StartKind::Rest
        } else {
            StartKind::Equilibrium
        }) {
            StartKind::Rest => Start::Rest,
            StartKind::Equilibrium => Start::Equilibrium {
                limits: cprrm::tension::TensionLimits::new(
                    limits.iter().map(|l| l.0).collect::<Vec<_>>().into(),
                    limits.iter().map(|l| l.1).collect::<Vec<_>>().into(),
                )
                .map_err(|e| invalid("tension", e.to_string()))?,
                method: if n == geometry_dof(platform.is_some()) {
                    cprrm::tension::Method::Unique
                } else {
                    self.controller.tension_method.method()
                },
            },
        };
        let dynamics = Dynamics::new(kin, carrier, drives, formulation, literal);
        let sensors = self.sensors(n)?;
        let (controller_dynamics, controller_platform) =
            self.controller_belief(&dynamics, platform.as_ref().map(|pb| &pb.body))?;
        Ok(Model {
            platform,
            controller_platform,
            start: start_rule,
            dynamics,
            controller_dynamics,
            sensors,
            cable,
            rigid_state: md.rigid_state,
            trajectory,
            controller,
            sampling,
            p0: start,
            theta0,
            t_end_s: duration,
            dt_out_s: interval,
            method,
            rated_voltage_v: rated,
            tracking_limit_m: tracking_limit,
            tension_limits_n: self.tension_limits()?,
            severities: self.verdict,
            interference: self.interference_spec()?,
        })
    }
}
