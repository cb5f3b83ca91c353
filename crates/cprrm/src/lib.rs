//! # cprrm: cable-suspended parallel robots with realistic winches
//!
//! A library of the CPRRM robot of Filipovic and Kevac: a camera carrier hung
//! from three cables, each driven by a DC motor and a *two-cylinder* winch that
//! winds the cable in smooth radial layers. All quantities are SI `f64` (m, s,
//! rad, V, A, N, N m); `docs/model.md` of the project is the specification.
//!
//! The modules follow one simulation step, each using only those above it:
//!
//! | module | what |
//! |---|---|
//! | [`geometry`] | workspace box, hanging points, cable routing, `A = d rho/dp`, static tensions |
//! | [`winch`] | the [`winch::Winch`] trait; two-cylinder, standard multi-layer and single-layer drums |
//! | [`kinematics`] | IK, FK, `J_M` (eq. 32), `E` (eq. 31), the `exact` and `paper` accountings |
//! | [`platform`] | 6-DOF platforms (3R3T): pose, rigid body, `rho`, `A` (n x 6), `rhoddot`, FK by Levenberg-Marquardt |
//! | [`actuator`] | DC motor + gear: the `G_v`, `L_v`, `S_v` of eq. (42) |
//! | [`dynamics`] | torque maps (eq. 41, virtual work), tensions, rigid and elastic forward dynamics |
//! | [`statics`] | the statics of one pose (3T or 3R3T): lengths, structure matrix, tensions, winch angles |
//! | [`tension`] | tension distribution for `n` cables and `k` DOF: unique, closed forms (Pott 2009, 2014), QP/LP optimum |
//! | [`trajectory`] | paths (line, waypoints, helix, spline, pose file) and time scalings (trapezoid, S-curve, quintic, timed) |
//! | [`control`] | the [`control::Controller`] trait and the paper's [`control::Pid`] |
//! | [`integrate`] | RK4 and adaptive Dormand-Prince 5(4) with dense output and events |
//! | [`task`] | the task space: point mass (3T) or rigid body (3R3T), the one place that knows the motion pattern |
//! | [`sim`] | the one closed loop for every robot, its [`sim::Trace`] and [`sim::Summary`] |
//! | [`scenario`] | the TOML schema, its validation and the embedded paper case study |
//! | [`check`] | a reference against the tension limits and the motor ratings, from the inverse dynamics |
//! | [`platform_workspace`] | the 6-DOF wrench-feasible workspace: volume at a fixed orientation, angle ranges at a position |
//! | [`workspace`] | static and dynamic feasibility maps of the box and the path |
//! | [`sweep`] | parameter sweeps over scenario keys, in parallel |
//!
//! ## The whole pipeline in one example
//!
//! ```
//! use cprrm::scenario::Scenario;
//! use cprrm::winch::Region;
//!
//! // The paper's Section 4 case study, from the embedded scenario.
//! let model = Scenario::paper().build()?;
//! let out = cprrm::sim::run(&model);
//! assert!(out.error.is_none());
//!
//! let s = &out.summary;
//! // The motors stay well inside their 12 V rating ...
//! assert!(s.max_abs_voltage_v.iter().all(|u| *u < 12.0));
//! // ... winch 1 starts on the 0.018 m layer, in `con`, and leaves it ~0.8 s in ...
//! assert_eq!(s.regions[0].initial_region, Region::Con);
//! assert!((s.regions[0].switches[0].t_s - 0.8).abs() < 0.05);
//! // ... and the rigid model lets cable 3 push over the first part of the path.
//! assert!(s.tension_intervals.iter().any(|iv| iv.cable == 3 && iv.min_tension_n < 0.0));
//!
//! // The 1 ms trace holds every signal of the paper's figures 3-16.
//! assert_eq!(out.trace.samples.len(), 6301);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod actuator;
pub mod check;
pub mod control;
pub mod dynamics;
pub mod geometry;
pub mod integrate;
pub mod interference;
pub mod kinematics;
pub mod metrics;
pub mod noise;
pub mod optimize;
pub mod platform;
pub mod platform_workspace;
pub mod scenario;
pub mod sim;
pub mod statics;
pub mod sweep;
pub mod task;
pub mod tension;
pub mod trajectory;
pub mod winch;
pub mod workspace;
