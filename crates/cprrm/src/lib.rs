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
//! | [`check`] | a reference against the tension limits and the motor ratings, from the inverse dynamics |
//! | [`platform_workspace`] | the 6-DOF wrench-feasible workspace: volume at a fixed orientation, angle ranges at a position |
//! | [`workspace`] | static and dynamic feasibility maps of the box and the path |
//!
//! ## Files, presets and design loops
//!
//! This crate reads and writes no files. The TOML scenarios that build a
//! [`sim::Model`], the presets, the key paths, robot-file import, sweeps and
//! the optimiser (with their CSV files) are the crate `cprrm-scenario`, whose
//! front page runs the whole pipeline in one example.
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
pub mod platform;
pub mod platform_workspace;
pub mod sim;
pub mod statics;
pub mod task;
pub mod tension;
pub mod trajectory;
pub mod winch;
pub mod workspace;
