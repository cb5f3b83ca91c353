//! The run loop, the [`Trace`] it records and the run statistics.

use crate::winch::Region;

/// One recorded instant of a run. All quantities SI; index `i` is winch/cable
/// `i+1`. `dr_dt` and `dlw_dt` are time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Carrier position `p` [m].
    pub p: [f64; 3],
    /// Reference position [m].
    pub p_ref: [f64; 3],
    /// Carrier velocity [m/s].
    pub v: [f64; 3],
    /// Reference velocity [m/s].
    pub v_ref: [f64; 3],
    /// Composite speed `|pdot|` [m/s].
    pub vc: f64,
    /// Reference composite speed [m/s].
    pub vc_ref: f64,
    /// Winch angles [rad].
    pub theta: [f64; 3],
    /// Reference winch angles [rad].
    pub theta_ref: [f64; 3],
    /// Winch angular velocities [rad/s].
    pub omega: [f64; 3],
    /// Reference winch angular velocities [rad/s].
    pub omega_ref: [f64; 3],
    /// Motor voltages [V].
    pub u: [f64; 3],
    /// Motor currents [A].
    pub i: [f64; 3],
    /// Winch load torques `M_M` [N m].
    pub m: [f64; 3],
    /// Reference load torques [N m].
    pub m_ref: [f64; 3],
    /// Cable tensions [N] (negative = the rigid model lets the cable push).
    pub tension: [f64; 3],
    /// Moment arms `R` [m].
    pub r: [f64; 3],
    /// `dR/dt` [m/s].
    pub dr_dt: [f64; 3],
    /// Free lengths `lw` [m].
    pub lw: [f64; 3],
    /// `dlw/dt` [m/s].
    pub dlw_dt: [f64; 3],
    /// Inclinations `gamma` [rad].
    pub gamma: [f64; 3],
    /// Winch regions.
    pub region: [Region; 3],
}

/// The recorded samples of a run, at the output interval.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Samples in time order.
    pub samples: Vec<Sample>,
}
