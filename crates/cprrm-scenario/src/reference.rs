//! The scenario key reference: every key of the schema with its type, unit,
//! default, allowed values and the robots it applies to.
//!
//! [`KEYS`] holds what the schema cannot say about itself (a sentence, the
//! unit, which robots read the key); everything else is read off the schema:
//! the defaults from the serde defaults of [`Scenario`] and its sections,
//! the allowed values of the named choices from the variants serde accepts
//! (by offering it a value that is not one and reading the refusal), and the
//! list of keys itself from the fields serde expects in each table (the
//! same probe with an unknown key). The tests fail when a table of the
//! schema has a key without an entry here, when an entry names no key, and
//! when `docs/scenario.md` is not [`markdown`]'s output.
//!
//! [`commented_toml`] prints a preset with every key that applies to its
//! robot: the preset's own lines as they are, and each key it leaves out
//! added where it belongs, with its explanation (set to its value, or
//! commented out when it has no value of its own).

use super::{PatternKind, Scenario, ScenarioError, PRESETS};
use std::fmt::Write as _;

/// Which robots read a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Robots {
    /// Point-mass (`3T`) and 6-DOF platform (`3R3T`) robots.
    Both,
    /// Point-mass (`3T`) robots only.
    PointMass,
    /// 6-DOF platform (`3R3T`) robots only.
    Platform,
}

impl Robots {
    /// Whether a robot of `pattern` reads the key.
    pub fn applies_to(self, pattern: PatternKind) -> bool {
        match self {
            Robots::Both => true,
            Robots::PointMass => pattern == PatternKind::T3,
            Robots::Platform => pattern == PatternKind::R3T3,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Robots::Both => "3T, 3R3T",
            Robots::PointMass => "3T",
            Robots::Platform => "3R3T",
        }
    }
}

/// One key (or table) of the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyDoc {
    /// The dotted key; `[i]` stands for a table of an array
    /// (`winch[i].r0_m`), a table's own entry has the type `table`.
    pub key: &'static str,
    /// The TOML type: `float`, `integer`, `bool`, `string`, `choice`,
    /// `[float; 3]`, `table`, `array of tables`, ...
    pub ty: &'static str,
    /// SI unit (`-`: none).
    pub unit: &'static str,
    /// The robots that read it.
    pub robots: Robots,
    /// What it is, with its range.
    pub doc: &'static str,
    /// The default where the schema has no value of its own (an optional
    /// key, or a required one); empty when the schema gives it.
    pub default: &'static str,
}

const fn k(
    key: &'static str,
    ty: &'static str,
    unit: &'static str,
    robots: Robots,
    doc: &'static str,
    default: &'static str,
) -> KeyDoc {
    KeyDoc {
        key,
        ty,
        unit,
        robots,
        doc,
        default,
    }
}

use Robots::{Both, Platform, PointMass};

/// Every key of the schema, table by table, in the order a scenario file
/// writes them.
pub const KEYS: &[KeyDoc] = &[
    k("name", "string", "-", Both, "Free text naming the run; shown in summaries and reports.", ""),
    k("robot", "table", "-", Both, "The motion pattern.", ""),
    k("robot.pattern", "choice", "-", Both, "`3T`: a point mass (3 translations); `3R3T`: a rigid platform (3 rotations, 3 translations).", ""),
    k("workspace", "table", "-", Both, "The box the carrier or platform moves in; the CPRRM's frame corners.", ""),
    k("workspace.d_m", "float", "m", Both, "Box length along x, > 0; origin at an upper corner, z up (3R3T: used when `lower_m`/`upper_m` are not given).", ""),
    k("workspace.s_m", "float", "m", Both, "Box width along y, > 0.", ""),
    k("workspace.v_m", "float", "m", Both, "Box height along -z, > 0.", ""),
    k("workspace.lower_m", "[float; 3]", "m", Platform, "Lower corner of the box (world frame), given with `upper_m`, instead of `d_m`, `s_m`, `v_m`.", "none (the box from d_m, s_m, v_m)"),
    k("workspace.upper_m", "[float; 3]", "m", Platform, "Upper corner of the box; the platform's reference point stays strictly below `upper_m[2]`.", "none"),
    k("cable", "array of tables", "-", Both, "One `[[cable]]` table per cable, numbered 1..n in file order. Without any, the robot is the paper's CPRRM (3 cables, cable 1 through the ring). At least 3 (3T) or 6 (3R3T).", "none (the CPRRM)"),
    k("cable[i].anchor_m", "[float; 3]", "m", Both, "Frame anchor a_i (world frame): the guide pulley where the cable leaves the frame. Required.", "required"),
    k("cable[i].ring_end_m", "[float; 3]", "m", PointMass, "Ring route: the anchor a_i' where the cable ends fixed after running through a ring on the carrier (the CPRRM's cable 1).", "none (a plain route)"),
    k("cable[i].attachment_m", "[float; 3]", "m", Both, "Attachment b_i on the carrier (offset from its reference point) or in the platform frame.", "[0.0, 0.0, 0.0]"),
    k("cable[i].initial_wound_m", "float", "m", Both, "Cable wound on the drum at t = 0, > 0 and at most the drum's capacity.", "the winch table's initial_wound_m"),
    k("cable[i].tension_min_n", "float", "N", Both, "Smallest allowed tension of this cable, >= 0.", "tension.min_n"),
    k("cable[i].tension_max_n", "float", "N", Both, "Largest allowed tension of this cable, >= tension_min_n.", "tension.max_n"),
    k("cable[i].motor", "inline table", "-", Both, "Keys of `[motor]` that differ for this cable's drive, e.g. `{ resistance_ohm = 3.1 }`.", "none ([motor])"),
    k("cable[i].gear", "inline table", "-", Both, "Keys of `[gear]` that differ for this cable's drive, e.g. `{ ratio = 5.0 }`.", "none ([gear])"),
    k("tension", "table", "-", Both, "Tension limits of every cable, for the tension distribution, the workspace and the path checks.", ""),
    k("tension.min_n", "float", "N", Both, "Smallest allowed tension, >= 0.", ""),
    k("tension.max_n", "float", "N", Both, "Largest allowed tension, >= min_n.", ""),
    k("carrier", "table", "-", PointMass, "The point mass under gravity (3R3T: `[platform]`).", ""),
    k("carrier.mass_kg", "float", "kg", PointMass, "Carrier mass m, > 0 (paper: 0.319).", ""),
    k("carrier.gravity_m_per_s2", "float", "m/s^2", PointMass, "Gravity g, >= 0, along -z.", ""),
    k("platform", "table", "-", Platform, "The rigid body of a 3R3T robot. Required for 3R3T, refused for 3T.", "required for 3R3T"),
    k("platform.mass_kg", "float", "kg", Platform, "Platform mass, > 0. Required.", "required"),
    k("platform.inertia_kg_m2", "[[float; 3]; 3]", "kg m^2", Platform, "Inertia tensor about the centre of mass, platform frame, by rows; symmetric positive definite. Required.", "required"),
    k("platform.com_m", "[float; 3]", "m", Platform, "Centre of mass in the platform frame.", "[0.0, 0.0, 0.0]"),
    k("platform.gravity_m_per_s2", "float", "m/s^2", Platform, "Gravity g, >= 0, along -z.", "9.80665"),
    k("platform.orientation_rad", "[float; 3]", "rad", Platform, "Orientation (a, b, c), R = Rx(a) Ry(b) Rz(c), at the start of the reference path (held along it without `orientation_end_rad`).", "[0.0, 0.0, 0.0]"),
    k("platform.orientation_end_rad", "[float; 3]", "rad", Platform, "Orientation at the end of the path: the reference turns from `orientation_rad` to it by slerp, with the path's timing (exact angular velocity and acceleration).", "none (constant orientation)"),
    k("winch", "array of tables", "-", Both, "The drums (required): without `[[cable]]` exactly three (the CPRRM); with n cables one table shared by all, or n (table i drives cable i).", "required"),
    k("winch[i].kind", "choice", "-", Both, "Drum: the paper's two-cylinder winch, a standard multi-layer drum or a single-layer drum.", ""),
    k("winch[i].r0_m", "float", "m", Both, "Bare-drum radius r0 (the first layer's cable centreline), > 0 (assumed).", ""),
    k("winch[i].cable_diameter_m", "float", "m", Both, "Cable diameter dc, > 0 (from the paper's layer radii); not used by the single-layer geometry, but checked.", ""),
    k("winch[i].guide_point_m", "[float; 2]", "m", Both, "Guide point G = (x_w, y_w) in the winch plane from the drum axis; outside the full drum (assumed).", ""),
    k("winch[i].layers", "integer", "-", Both, "Capacity in layers (in turns for single-layer), >= 1.", ""),
    k("winch[i].initial_wound_m", "float", "m", Both, "Wound length s_i(0) at t = 0, > 0 and at most the capacity.", "0.256180 (winch 1), 0.241903 (winches 2, 3): the case study's calibration"),
    k("motor", "table", "-", Both, "The DC motor of every drive (eq. 42), on its own shaft; per cable: `cable[i].motor`.", ""),
    k("motor.resistance_ohm", "float", "Ohm", Both, "Armature resistance R_r, > 0.", ""),
    k("motor.torque_constant_nm_per_a", "float", "N m/A", Both, "Torque constant C_M, > 0.", ""),
    k("motor.back_emf_v_s_per_rad", "float", "V s/rad", Both, "Back-EMF constant C_E, > 0 (equals C_M in SI for an ideal motor).", ""),
    k("motor.rotor_inertia_kg_m2", "float", "kg m^2", Both, "Rotor inertia J_r, >= 0.", ""),
    k("motor.viscous_friction_nm_s_per_rad", "float", "N m s/rad", Both, "Viscous friction B_C on the motor shaft, >= 0.", ""),
    k("motor.rated_voltage_v", "float", "V", Both, "Rated voltage (paper: 12); the controller clamps to it.", ""),
    k("motor.rated_current_a", "float", "A", Both, "Peak current rating (assumed); `cprrm check` and the summary compare the current against it.", ""),
    k("motor.rated_speed_rad_per_s", "float", "rad/s", Both, "Speed rating of the motor shaft (assumed), compared against N thetadot.", ""),
    k("motor.rated_continuous_current_a", "float", "A", Both, "Continuous (thermal) current rating, > 0: the run's RMS current is judged against it.", "motor.rated_current_a"),
    k("gear", "table", "-", Both, "Gear and drum inertia of every drive; per cable: `cable[i].gear`.", ""),
    k("gear.ratio", "float", "-", Both, "Ratio N, motor turns per winch turn, > 0.", ""),
    k("gear.efficiency", "float", "-", Both, "Efficiency eta, in (0, 1].", ""),
    k("gear.drum_inertia_kg_m2", "float", "kg m^2", Both, "Drum inertia J_d about the winch axis, >= 0.", ""),
    k("controller", "table", "-", Both, "The controller and how it is sampled.", ""),
    k("controller.kind", "choice", "-", Both, "The paper's PID on the winch angles; the PID plus the inverse-dynamics feedforward; task-space computed torque.", ""),
    k("controller.kp", "float or [float]", "V/rad", Both, "Proportional gain Kp, > 0 (paper: 75.5); one value, or one per cable.", ""),
    k("controller.ki", "float or [float]", "V/(rad s)", Both, "Integral gain Ki, >= 0 (paper: 10.5); one, or one per cable.", ""),
    k("controller.kd", "float or [float]", "V s/rad", Both, "Derivative gain Kd, >= 0 (paper: 0.9); one, or one per cable.", ""),
    k("controller.u_max_v", "float", "V", Both, "Voltage clamp, > 0.", "the smallest motor.rated_voltage_v"),
    k("controller.kp_task_per_s2", "float", "1/s^2", Both, "`computed-torque`: task-space position gain, > 0 (900: a 30 rad/s loop).", ""),
    k("controller.kd_task_per_s", "float", "1/s", Both, "`computed-torque`: task-space velocity gain, >= 0 (60: critically damped).", ""),
    k("controller.ki_task_per_s3", "float", "1/s^3", Both, "`computed-torque`: task-space integral gain, >= 0.", ""),
    k("controller.tension_method", "choice", "-", Both, "Tension distribution of the model-based controllers for more than 3 cables (3 cables: the unique solve).", ""),
    k("controller.period_s", "float", "s", PointMass, "Control period for sampled-data control with a zero-order hold, > 0.", "none (continuous time, the paper's)"),
    k("controller.encoder_counts_per_turn", "integer", "-", Both, "Sampled data: encoder counts per winch turn; the measured angles are rounded to whole counts (0: ideal).", ""),
    k("controller.voltage_resolution_v", "float", "V", Both, "Sampled data: voltage resolution, >= 0 (0: none).", ""),
    k("controller.delay", "bool", "-", Both, "Sampled data: apply each voltage one period late.", ""),
    k("controller.angle_noise_rad", "float", "rad", Both, "Sampled data: standard deviation of the measured winch angles' noise, >= 0, drawn once per control instant (seeded by simulation.seed).", ""),
    k("controller.rate_noise_rad_per_s", "float", "rad/s", Both, "Sampled data: standard deviation of the measured winch rates' noise, >= 0 (not with a quantising encoder, whose rates are differences).", ""),
    k("controller.current_noise_a", "float", "A", Both, "Standard deviation of a current sensor's noise; refused above 0 while no built-in controller reads the current.", ""),
    k("controller.encoder_offset_rad", "float or [float]", "rad", Both, "Sampled data: constant offset of each measured angle; one value, or one per cable.", ""),
    k("controller.model", "table", "-", Both, "What the controller believes, as overrides of the plant's parameters (absent keys: the plant's). Used by the feedforward, computed torque, their forward kinematics and tension distribution.", "none (the plant)"),
    k("controller.model.carrier", "override table", "-", PointMass, "Keys of `[carrier]` the controller believes, e.g. `mass_kg = 0.35`.", "none"),
    k("controller.model.platform", "override table", "-", Platform, "Keys of `[platform]` the controller believes (mass_kg, inertia_kg_m2, com_m).", "none"),
    k("controller.model.motor", "override table", "-", Both, "Keys of `[motor]` the controller believes, e.g. `resistance_ohm`.", "none"),
    k("controller.model.gear", "override table", "-", Both, "Keys of `[gear]` the controller believes.", "none"),
    k("controller.model.elastic", "override table", "-", Both, "Keys of `[model.elastic]` the controller believes (`ea_n`).", "none"),
    k("controller.model.cable", "array of override tables", "-", Both, "Per-cable overrides as in `[[cable]]`, table i for cable i.", "none"),
    k("controller.model.winch", "array of override tables", "-", Both, "Overrides of the `[[winch]]` tables, one per winch table.", "none"),
    k("controller.model.drum_radius_scale", "float or [float]", "-", Both, "Scale of each drum's bare radius r0 that the controller believes, > 0; one value, or one per cable.", "1"),
    k("trajectory", "table", "-", Both, "A geometric path and a time scaling along it; the carrier or platform starts at its first point.", ""),
    k("trajectory.path", "choice", "-", Both, "The path: a line `start_m` -> `end_m`, a polyline through `waypoints_m`, a circle, a helix, a cubic spline through `waypoints_m`, or timed points from a CSV `file`.", "line"),
    k("trajectory.timing", "choice", "-", Both, "The time scaling: trapezoid (the paper's), jerk-limited s-curve, quintic rest to rest, or timed (from the file or `times_s`).", "trapezoid (timed for path = \"file\")"),
    k("trajectory.start_m", "[float; 3]", "m", Both, "Start of the line and initial position, inside the box.", ""),
    k("trajectory.end_m", "[float; 3]", "m", Both, "End of the line, inside the box, distinct from the start.", ""),
    k("trajectory.v_max_m_per_s", "float", "m/s", Both, "Cruise (trapezoid, s-curve) or peak (quintic) speed, > 0 (the paper prints 0.83, which contradicts its own timeline).", ""),
    k("trajectory.ramp_s", "float", "s", Both, "Duration of each speed ramp of the trapezoid, > 0.", ""),
    k("trajectory.waypoints_m", "[[float; 3]]", "m", Both, "Waypoints of `waypoints` or `spline`, at least 2, inside the box.", "four points at 0.3/0.7 of d and s, 0.4 to 0.6 of v"),
    k("trajectory.blend", "[bool]", "-", Both, "Per interior waypoint: blend the corner (true) or stop there (false).", "all blended, unless stop_at_waypoints"),
    k("trajectory.stop_at_waypoints", "bool", "-", Both, "Stop at every interior waypoint; `blend` takes precedence.", "false"),
    k("trajectory.blend_radius_m", "float", "m", Both, "Radius of the blending arcs, > 0, reduced where an arc would use more than half a segment.", "0.05 min(d, s)"),
    k("trajectory.spline_ends", "choice", "-", Both, "End conditions of the spline: zero curvature, or tangent along the first and last chords.", "natural"),
    k("trajectory.times_s", "[float]", "s", Both, "Times of the waypoints for `spline` with `timing = \"timed\"`, one per waypoint, increasing.", "none"),
    k("trajectory.centre_m", "[float; 3]", "m", Both, "Centre of the circle or helix.", "the middle of the box"),
    k("trajectory.radius_m", "float", "m", Both, "Radius of the circle or helix, > 0.", "0.25 min(d, s)"),
    k("trajectory.normal", "[float; 3]", "-", Both, "Axis of the circle or helix, non-zero; the motion starts at centre + radius u, u the x axis projected on its plane.", "[0.0, 0.0, 1.0]"),
    k("trajectory.turns", "float", "-", Both, "Turns of the circle or helix, > 0.", "1"),
    k("trajectory.pitch_m", "float", "m", Both, "Rise of the helix per turn along `normal` (0: a circle); not allowed with `circle`.", "0.1 v"),
    k("trajectory.file", "string", "-", Both, "CSV of timed points for `path = \"file\"`: rows t,x,y,z (or t,x,y,z,a,b,c; orientation ignored), header optional (a UTF-8 byte-order mark is skipped), relative to the current directory.", "none"),
    k("trajectory.a_max_m_per_s2", "float", "m/s^2", Both, "Acceleration limit of the s-curve, > 0.", "v_max_m_per_s / ramp_s"),
    k("trajectory.j_max_m_per_s3", "float", "m/s^3", Both, "Jerk limit of the s-curve, > 0.", "4 a_max_m_per_s2 / ramp_s"),
    k("trajectory.duration_s", "float", "s", Both, "Duration of the motion, > 0: of the s-curve (at most its limits allow) or of the quintic.", "quintic: 1.875 L / v_max_m_per_s"),
    k("model", "table", "-", Both, "Which model to simulate.", ""),
    k("model.formulation", "choice", "-", Both, "`exact`: exact wound length, M = R T; `paper-vw`: the paper's w = theta R with the virtual-work map; `paper`: the literal eq. 30, 41, 42 (the CPRRM only).", ""),
    k("model.cable", "choice", "-", Both, "Rigid, bilateral cables, or elastic, unilateral ones (`[model.elastic]`); elastic not with `paper`.", ""),
    k("model.rigid_state", "choice", "-", PointMass, "State of rigid cables: `auto` (the winch angles for 3 cables, the carrier's position otherwise), `winch-angles` (3 cables) or `carrier` (any n).", ""),
    k("model.literal_map", "table", "-", PointMass, "Options of the literal eq. (41) map, used by `formulation = \"paper\"` (always checked).", ""),
    k("model.literal_map.pd_source", "choice", "-", PointMass, "Velocity in P_d: the actual or the reference carrier velocity.", ""),
    k("model.literal_map.eps_m_per_s", "float", "m/s", PointMass, "Below |pdot_i| < eps the term E_i / pdot_i is dropped, >= 0.", ""),
    k("model.literal_map.cond_max", "float", "-", PointMass, "The run stops when the map's 1-norm condition number exceeds this, >= 1.", ""),
    k("model.elastic", "table", "-", Both, "Elastic cables, used by `cable = \"elastic\"` (always checked).", ""),
    k("model.elastic.ea_n", "float", "N", Both, "Axial stiffness EA, > 0; cable i has k_i = EA / L_i.", ""),
    k("model.elastic.damping_time_s", "float", "s", Both, "Stiffness-proportional damping time beta, >= 0: c_i = beta k_i.", ""),
    k("simulation", "table", "-", Both, "Integration and output.", ""),
    k("simulation.duration_s", "float", "s", Both, "Simulated time, > 0.", ""),
    k("simulation.output_interval_s", "float", "s", Both, "Trace sample interval, > 0 and <= duration_s.", ""),
    k("simulation.method", "choice", "-", Both, "Adaptive Dormand-Prince 5(4) or classical RK4 with the fixed step `rk4_step_s`, both with events at drum junctions and breakpoints.", ""),
    k("simulation.rk4_step_s", "float", "s", Both, "RK4 step, > 0, at most 1e7 steps over duration_s.", ""),
    k("simulation.rtol", "float", "-", Both, "Dormand-Prince relative tolerance, > 0.", ""),
    k("simulation.atol", "float", "state units", Both, "Dormand-Prince absolute tolerance, > 0.", ""),
    k("simulation.max_step_s", "float", "s", Both, "Dormand-Prince largest step, >= 1e-12 s.", ""),
    k("simulation.tracking_limit_m", "float", "m", Both, "Tracking limit, > 0: where |p_ref - p| exceeds it the summary reports the tracking lost, from when.", ""),
    k("simulation.max_trace_mib", "integer", "MiB", Both, "Largest trace a run may record, >= 1.", ""),
    k("simulation.max_steps", "integer", "-", Both, "Step budget, >= 1: a run that needs more stops with a numerical failure naming this key.", ""),
    k("simulation.start", "choice", "-", Both, "`equilibrium`: static equilibrium at the reference's first pose (tensions of the static wrench within the limits, holding voltages, a bumpless controller); `rest`: zero controller states, the paper's.", "rest for the paper's CPRRM, equilibrium otherwise"),
    k("simulation.tracking_limit_rad", "float", "rad", Platform, "Orientation tracking limit, > 0: where the angle of R_ref R^T exceeds it, tracking is lost.", ""),
    k("simulation.seed", "integer", "-", Both, "Seed of the sensor noise: the same seed gives the same trace to the bit on any machine and thread count.", ""),
    k("obstacle", "array of tables", "-", Both, "Boxes and cylinders the cables must not touch (`cprrm interference`).", "none"),
    k("obstacle[i].name", "string", "-", Both, "A name for the reports.", "obstacle i"),
    k("obstacle[i].shape", "string", "-", Both, "`box` or `cylinder`. Required.", "required"),
    k("obstacle[i].center_m", "[float; 3]", "m", Both, "Box: centre (world frame).", "none"),
    k("obstacle[i].size_m", "[float; 3]", "m", Both, "Box: edge lengths along x, y, z, each > 0.", "none"),
    k("obstacle[i].from_m", "[float; 3]", "m", Both, "Cylinder: centre of one end face.", "none"),
    k("obstacle[i].to_m", "[float; 3]", "m", Both, "Cylinder: centre of the other end face, distinct from from_m.", "none"),
    k("obstacle[i].radius_m", "float", "m", Both, "Cylinder: radius, > 0.", "none"),
    k("interference", "table", "-", Both, "When cables count as touching.", ""),
    k("interference.clearance_m", "float", "m", Both, "Distance at or below which a cable touches another cable or an obstacle (e.g. the cable diameter), >= 0.", ""),
    k("verdict", "table", "-", Both, "The severity (`ignore`, `warn`, `fail`) of each kind of finding (docs/verdicts.md).", ""),
    k("verdict.numerical_failure", "choice", "-", Both, "An error stopped the run (default fail: nothing after it was computed).", ""),
    k("verdict.stopped_mid_path", "choice", "-", Both, "The run ends before the reference motion (default fail).", ""),
    k("verdict.tracking_lost", "choice", "-", Both, "The tracking error exceeds simulation.tracking_limit_m (or _rad) (default fail).", ""),
    k("verdict.tension_below_min", "choice", "-", Both, "A tension below its minimum: rigid pushing, elastic slack (default warn).", ""),
    k("verdict.tension_above_max", "choice", "-", Both, "A tension above its maximum (default warn).", ""),
    k("verdict.voltage_clamp", "choice", "-", Both, "Time on the controller's voltage clamp (default warn).", ""),
    k("verdict.voltage_rating", "choice", "-", Both, "|u| above motor.rated_voltage_v (default warn).", ""),
    k("verdict.peak_current", "choice", "-", Both, "Peak |i| above motor.rated_current_a (default warn).", ""),
    k("verdict.rms_current", "choice", "-", Both, "RMS current above motor.rated_continuous_current_a (default warn).", ""),
    k("verdict.speed", "choice", "-", Both, "N |thetadot| above motor.rated_speed_rad_per_s (default warn).", ""),
    k("verdict.reference_gap", "choice", "-", Both, "The reference held at a layer junction (default warn).", ""),
    k("verdict.cable_cable_contact", "choice", "-", Both, "Two cables within interference.clearance_m of each other, or passing through each other, at a simulated pose (default fail).", ""),
    k("verdict.cable_platform_contact", "choice", "-", Platform, "A cable through the convex hull of the platform's attachment points at a simulated pose (default warn).", ""),
    k("verdict.cable_obstacle_contact", "choice", "-", Both, "A cable within interference.clearance_m of an [[obstacle]] at a simulated pose (default fail).", ""),
    k("verdict.strict", "bool", "-", Both, "Every finding fails (as `--strict`).", ""),
];

/// The reference entry of a key (`winch[2].r0_m` finds `winch[i].r0_m`).
pub fn lookup(key: &str) -> Option<&'static KeyDoc> {
    let generic = generic_key(key);
    KEYS.iter().find(|d| d.key == generic)
}

/// `winch[2].r0_m` -> `winch[i].r0_m`.
fn generic_key(key: &str) -> String {
    let mut out = String::with_capacity(key.len());
    let mut rest = key;
    while let Some(open) = rest.find('[') {
        out.push_str(&rest[..open]);
        match rest[open..].find(']') {
            Some(close) => {
                out.push_str("[i]");
                rest = &rest[open + close + 1..];
            }
            None => {
                rest = &rest[open..];
                break;
            }
        }
    }
    out.push_str(rest);
    out
}

/// The preset a probe of `key` runs on: one that has the key's table.
fn probe_base(key: &str) -> Scenario {
    let name = if key.starts_with("platform") || key.starts_with("workspace.lower") {
        "ipanema1"
    } else if key.starts_with("cable") {
        "camera4"
    } else {
        "paper"
    };
    Scenario::preset(name).expect("the presets parse").0
}

/// Backticked words after "expected" in a serde refusal.
fn expected_words(message: &str) -> Vec<String> {
    let Some(at) = message.find("expected") else {
        return Vec::new();
    };
    message[at..]
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// The keys serde expects in the table `table` (`""`: the top level;
/// `winch[i]`, `model.literal_map`, ...), read from its refusal of an
/// unknown key.
pub fn schema_fields(table: &str) -> Vec<String> {
    const PROBE: &str = "zz_not_a_key";
    if table == "obstacle[i]" {
        // No preset has an obstacle (and `set` addresses no obstacle
        // table): offer the table itself the unknown key.
        return match toml::from_str::<super::ObstacleSection>(&format!("{PROBE} = 0")) {
            Ok(_) => Vec::new(),
            Err(e) => expected_words(&e.to_string()),
        };
    }
    let concrete = table.replace("[i]", "[1]");
    let key = if concrete.is_empty() {
        PROBE.to_string()
    } else {
        format!("{concrete}.{PROBE}")
    };
    match probe_base(table).set(&key, "0") {
        Ok(()) => Vec::new(),
        Err(e) => expected_words(&e.to_string()),
    }
}

/// The values serde accepts for a `choice` key, read from its refusal of
/// one that is not.
pub fn allowed_values(key: &str) -> Vec<String> {
    let concrete = key.replace("[i]", "[1]");
    match probe_base(key).set(&concrete, "\"zz-not-a-value\"") {
        Ok(()) => Vec::new(),
        Err(e) => expected_words(&e.to_string()),
    }
}

/// A TOML value on one line (tables inline).
fn inline(v: &toml::Value) -> String {
    match v {
        toml::Value::Table(t) => {
            let items: Vec<String> = t
                .iter()
                .map(|(k, v)| format!("{k} = {}", inline(v)))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
        toml::Value::Array(a) => {
            let items: Vec<String> = a.iter().map(inline).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

/// The value at a dotted generic key in the serialized scenario `root`
/// (`[i]`: the first table of the array).
fn value_at<'a>(root: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut t = root;
    let parts: Vec<&str> = key.split('.').collect();
    for (n, part) in parts.iter().enumerate() {
        let (name, indexed) = match part.strip_suffix("[i]") {
            Some(name) => (name, true),
            None => (*part, false),
        };
        let mut v = t.get(name)?;
        if indexed {
            v = v.as_array()?.first()?;
        }
        if n + 1 == parts.len() {
            return Some(v);
        }
        t = v.as_table()?;
    }
    None
}

/// The schema's defaults, as TOML: a scenario of defaults only (one
/// default `[[winch]]` table, one default `[[cable]]` table and a
/// `[platform]` with its required keys, for their optional keys' defaults).
fn defaults_table() -> toml::Table {
    let sc = Scenario::from_toml_str(
        "[[winch]]\n[[cable]]\n[platform]\nmass_kg = 1.0\ninertia_kg_m2 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
    )
    .expect("a scenario of defaults parses");
    toml::Table::try_from(&sc).expect("a scenario serializes")
}

/// The reference as Markdown: `docs/scenario.md`
/// (`cprrm scenario --reference`).
pub fn markdown() -> String {
    let defaults = defaults_table();
    let mut md = String::new();
    md.push_str(
        "# Scenario keys\n\n\
         <!-- Generated by `cprrm scenario --reference` from the schema \
         (crates/cprrm-scenario/src/reference.rs); do not edit by hand: a test \
         fails when this file is stale or a key is missing. -->\n\n\
         Every key of a scenario TOML file, table by table. Units are SI and in \
         the key's name (`_m`, `_s`, `_n`, `_v`, `_kg`); the default is what an \
         omitted key takes; **applies to** says which robots read it: `3T` \
         (a point mass, `robot.pattern = \"3T\"`) and `3R3T` (a 6-DOF \
         platform). Every table and every key may be omitted except where it \
         says *required*. Unknown keys are errors. `cprrm scenario --preset \
         NAME` prints a preset with every key that applies to its robot; \
         `--set KEY=VALUE` sets any key on the command line (`winch[2].r0_m`: \
         winch 2; `winch.r0_m`: every winch).\n\n\
         The guide to describing your own robot is [guide.md](guide.md).\n",
    );
    let mut open_table = None;
    for d in KEYS {
        let is_table = d.ty == "table" || d.ty == "array of tables";
        if is_table {
            let header = if d.ty == "array of tables" {
                format!("[[{}]]", d.key)
            } else {
                format!("[{}]", d.key)
            };
            let _ = write!(
                md,
                "\n## `{header}`\n\n{} Applies to {}.{}\n\n\
                 | key | type | unit | default | allowed | applies to | description |\n\
                 |---|---|---|---|---|---|---|\n",
                d.doc,
                d.robots.label(),
                if d.default.is_empty() {
                    String::new()
                } else {
                    format!(" Default: {}.", d.default)
                }
            );
            open_table = Some(d.key);
            continue;
        }
        if open_table.is_none() {
            md.push_str(
                "\n## Top level\n\n| key | type | unit | default | allowed | applies to | description |\n\
                 |---|---|---|---|---|---|---|\n",
            );
            open_table = Some("");
        }
        let default = match value_at(&defaults, d.key) {
            Some(v) if d.default.is_empty() => format!("`{}`", inline(v)),
            _ if d.default.is_empty() => "none".to_string(),
            _ => d.default.to_string(),
        };
        let allowed = if d.ty == "choice" {
            allowed_values(d.key)
                .iter()
                .map(|v| format!("`\"{v}\"`"))
                .collect::<Vec<_>>()
                .join(", ")
        } else {
            String::new()
        };
        let short = d.key.rsplit('.').next().unwrap_or(d.key);
        let _ = writeln!(
            md,
            "| `{short}` | {} | {} | {} | {} | {} | {} |",
            d.ty.replace('|', "\\|"),
            d.unit,
            default.replace('|', "\\|"),
            allowed,
            d.robots.label(),
            d.doc.replace('|', "\\|"),
        );
    }
    md
}

/// A header line of a table: `[name]` or `[[name]]` (with an optional
/// comment), not an array value.
fn table_header(line: &str) -> Option<(&str, bool)> {
    let body = line.split('#').next()?.trim();
    let (name, array) =
        if let Some(inner) = body.strip_prefix("[[").and_then(|b| b.strip_suffix("]]")) {
            (inner, true)
        } else if let Some(inner) = body.strip_prefix('[').and_then(|b| b.strip_suffix(']')) {
            (inner, false)
        } else {
            return None;
        };
    let name = name.trim();
    let bare = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.');
    bare.then_some((name, array))
}

/// The comment line(s) that explain a key in [`commented_toml`].
fn explain(d: &KeyDoc) -> String {
    let unit = if d.unit == "-" {
        String::new()
    } else {
        format!(" [{}]", d.unit)
    };
    let allowed = if d.ty == "choice" {
        let v = allowed_values(d.key);
        format!(" One of: {}.", v.join(", "))
    } else {
        String::new()
    };
    let default = if d.default.is_empty() {
        String::new()
    } else {
        format!(" Default: {}.", d.default)
    };
    format!(
        "# {}{unit}:{allowed}{default} {}\n",
        d.key.rsplit('.').next().unwrap_or(d.key),
        d.doc
    )
}

/// The lines that add the keys of `table` (a generic name: `""`, `winch[i]`)
/// that `present` lacks, for a robot of `pattern`; values from `values`.
fn missing_lines(
    table: &str,
    present: Option<&toml::Table>,
    values: Option<&toml::Table>,
    pattern: PatternKind,
    with_unset: bool,
) -> String {
    let mut out = String::new();
    for d in KEYS {
        let (parent, short) = match d.key.rsplit_once('.') {
            Some((p, s)) => (p, s),
            None => ("", d.key),
        };
        if parent != table
            || d.ty == "table"
            || d.ty == "array of tables"
            || !d.robots.applies_to(pattern)
        {
            continue;
        }
        if present.is_some_and(|t| t.contains_key(short)) {
            continue;
        }
        let value = values.and_then(|t| t.get(short));
        if value.is_none() && !with_unset {
            continue;
        }
        out.push_str(&explain(d));
        match value {
            Some(v) => {
                let _ = writeln!(out, "{short} = {}", inline(v));
            }
            None if with_unset => {
                let _ = writeln!(out, "# {short} =");
            }
            None => continue,
        }
    }
    out
}

/// The preset `name` as commented TOML with every key that applies to its
/// robot (`cprrm scenario --preset NAME`): the preset's own text, each key
/// it leaves out added to its table with its explanation (set to the value
/// the preset takes, or commented out where the key has no value), and the
/// tables it leaves out appended. It parses back to the preset.
///
/// # Errors
/// An unknown preset (the error lists the presets).
pub fn commented_toml(name: &str) -> Result<String, ScenarioError> {
    let (sc, text) = Scenario::preset(name)?;
    let pattern = sc.robot.pattern;
    let parsed: toml::Table = toml::from_str(text).expect("a preset is valid TOML");
    let values = toml::Table::try_from(&sc).expect("a scenario serializes");
    let lines: Vec<&str> = text.lines().collect();
    // Blocks: (start line, generic table name, concrete table path).
    let mut blocks: Vec<(usize, String, TablePath)> = vec![(0, String::new(), Vec::new())];
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    for (n, line) in lines.iter().enumerate() {
        if let Some((table, array)) = table_header(line) {
            let path: TablePath = if array {
                let c = counts.entry(table.to_string()).or_insert(0);
                *c += 1;
                vec![(table.to_string(), Some(*c - 1))]
            } else {
                table.split('.').map(|s| (s.to_string(), None)).collect()
            };
            let generic = if array {
                format!("{table}[i]")
            } else {
                table.to_string()
            };
            blocks.push((n, generic, path));
        }
    }
    let mut out = String::with_capacity(text.len() * 2);
    let seen: Vec<String> = blocks.iter().map(|b| b.1.clone()).collect();
    for (b, (start, generic, path)) in blocks.iter().enumerate() {
        let end = blocks.get(b + 1).map_or(lines.len(), |next| next.0);
        // Insert after the block's last key line, before the comments and
        // blank lines that introduce the next table.
        let mut cut = end;
        while cut > *start + usize::from(b > 0)
            && (lines[cut - 1].trim().is_empty() || lines[cut - 1].trim_start().starts_with('#'))
        {
            cut -= 1;
        }
        for line in &lines[*start..cut] {
            out.push_str(line);
            out.push('\n');
        }
        let present = resolve(&parsed, path);
        let vals = resolve(&values, path);
        let applies = lookup(if generic.is_empty() { "name" } else { generic })
            .is_none_or(|d| d.robots.applies_to(pattern));
        if applies {
            // Keys without a value are shown once, in the first table of an
            // array (`[[cable]]`), not repeated in every cable.
            let first = path.iter().all(|(_, index)| index.unwrap_or(0) == 0);
            out.push_str(&missing_lines(
                generic,
                present.as_ref(),
                vals.as_ref(),
                pattern,
                first,
            ));
        }
        for line in &lines[cut..end] {
            out.push_str(line);
            out.push('\n');
        }
    }
    // The tables the preset leaves out.
    for d in KEYS {
        if !(d.ty == "table" || d.ty == "array of tables") || !d.robots.applies_to(pattern) {
            continue;
        }
        let generic = if d.ty == "array of tables" {
            format!("{}[i]", d.key)
        } else {
            d.key.to_string()
        };
        if seen.contains(&generic) || value_at(&parsed, d.key).is_some() {
            continue;
        }
        let _ = write!(out, "\n# [{}] {}\n", d.key, d.doc);
        if d.ty == "array of tables" {
            // Absent (e.g. the CPRRM's implicit cables): an example, commented.
            let _ = writeln!(out, "# [[{}]]", d.key);
            for line in missing_lines(&generic, None, None, pattern, true).lines() {
                if line.starts_with('#') {
                    let _ = writeln!(out, "{line}");
                } else {
                    let _ = writeln!(out, "# {line}");
                }
            }
            continue;
        }
        let path: Vec<(String, Option<usize>)> =
            d.key.split('.').map(|s| (s.to_string(), None)).collect();
        let vals = resolve(&values, &path);
        let _ = writeln!(out, "[{}]", d.key);
        out.push_str(&missing_lines(&generic, None, vals.as_ref(), pattern, true));
    }
    Ok(out)
}

/// A table's place in a file: names, with an index into arrays of tables.
type TablePath = Vec<(String, Option<usize>)>;

/// The table at `path`.
fn resolve(root: &toml::Table, path: &[(String, Option<usize>)]) -> Option<toml::Table> {
    let mut t = root;
    for (name, index) in path {
        let mut v = t.get(name)?;
        if let Some(i) = index {
            v = v.as_array()?.get(*i)?;
        }
        t = v.as_table()?;
    }
    Some(t.clone())
}

/// The names of the presets, as a sentence: "`paper`, `camera4` or `ipanema1`".
pub fn preset_names() -> String {
    let names: Vec<String> = PRESETS.iter().map(|(n, _)| format!("`{n}`")).collect();
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        Some((last, _)) => last.clone(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tables of the reference, and the top level.
    fn tables() -> Vec<String> {
        let mut t = vec![String::new()];
        for d in KEYS {
            match d.ty {
                "table" => t.push(d.key.to_string()),
                "array of tables" => t.push(format!("{}[i]", d.key)),
                _ => {}
            }
        }
        t
    }

    #[test]
    fn every_key_of_the_schema_has_an_entry_and_every_entry_is_a_key() {
        for table in tables() {
            let fields = schema_fields(&table);
            assert!(
                !fields.is_empty(),
                "the probe of table `{table}` found no keys"
            );
            for f in &fields {
                let key = if table.is_empty() {
                    f.clone()
                } else {
                    format!("{table}.{f}")
                };
                assert!(
                    lookup(&key).is_some(),
                    "the schema has the key `{key}` but the reference (scenario/reference.rs, KEYS) has no entry for it"
                );
            }
            for d in KEYS {
                let (parent, short) = d.key.rsplit_once('.').unwrap_or(("", d.key));
                let parent_generic = parent.to_string();
                let own = if d.ty == "array of tables" {
                    d.key
                } else {
                    short
                };
                if parent_generic == table && d.ty != "array of tables" {
                    assert!(
                        fields.iter().any(|f| f == own),
                        "reference entry `{}` is not a key of the schema",
                        d.key
                    );
                }
            }
        }
    }

    #[test]
    fn the_probes_read_the_choices_and_the_fields_off_the_schema() {
        assert_eq!(
            allowed_values("controller.kind"),
            ["pid", "pid-feedforward", "computed-torque"]
        );
        assert_eq!(allowed_values("robot.pattern"), ["3T", "3R3T"]);
        assert_eq!(
            allowed_values("winch[i].kind"),
            ["two-cylinder", "multilayer", "single-layer"]
        );
        assert!(schema_fields("model").contains(&"rigid_state".to_string()));
        assert!(schema_fields("platform").contains(&"inertia_kg_m2".to_string()));
        for d in KEYS.iter().filter(|d| d.ty == "choice") {
            assert!(
                allowed_values(d.key).len() >= 2,
                "{}: no choices read",
                d.key
            );
        }
    }

    #[test]
    fn docs_scenario_md_is_the_generated_reference() {
        let committed = include_str!("../../../docs/scenario.md");
        let generated = markdown();
        if committed != generated {
            let line = committed
                .lines()
                .zip(generated.lines())
                .position(|(a, b)| a != b)
                .unwrap_or_else(|| committed.lines().count().min(generated.lines().count()));
            panic!(
                "docs/scenario.md is stale (first difference at line {}): regenerate it with \
                 `cargo run -p cprrm-cli -- scenario --reference > docs/scenario.md`",
                line + 1
            );
        }
    }

    #[test]
    fn every_preset_printed_with_all_its_keys_parses_back_to_itself() {
        for (name, _) in PRESETS {
            let (sc, _) = Scenario::preset(name).unwrap();
            let text = commented_toml(name).unwrap();
            let back = Scenario::from_toml_str(&text).unwrap_or_else(|e| {
                panic!("preset {name} printed with every key does not parse: {e}\n{text}")
            });
            assert_eq!(
                back, sc,
                "preset {name}: the printed TOML is another scenario"
            );
            for d in KEYS
                .iter()
                .filter(|d| d.robots.applies_to(sc.robot.pattern))
            {
                let short = d.key.rsplit('.').next().unwrap();
                let shown = if d.ty == "table" {
                    text.contains(&format!("[{}]", d.key))
                } else if d.ty == "array of tables" {
                    text.contains(&format!("[[{}]]", d.key))
                } else {
                    text.lines().any(|l| {
                        let l = l.trim_start_matches(['#', ' ']);
                        l.starts_with(&format!("{short} =")) || l.starts_with(&format!("{short}="))
                    })
                };
                assert!(shown, "preset {name}: key {} is not printed", d.key);
            }
            if sc.robot.pattern == PatternKind::T3 {
                assert!(
                    !text.contains("[platform]\n"),
                    "preset {name}: a 3T robot has no [platform]"
                );
            }
        }
        assert!(commented_toml("nope").is_err());
    }

    #[test]
    fn keys_are_found_by_their_indexed_names() {
        assert_eq!(lookup("winch[2].r0_m").unwrap().key, "winch[i].r0_m");
        assert_eq!(lookup("cable[10].anchor_m").unwrap().unit, "m");
        assert!(lookup("winch[2].nope").is_none());
        assert_eq!(preset_names(), "`paper`, `camera4` or `ipanema1`");
    }
}
