//! Running a model: integrate the closed loop, observe it, judge it.

use super::*;
use crate::dynamics::DynamicsError;
use crate::integrate::{integrate_with_stats, EventAction, IntegrateError, Stats};
use crate::task::{PointMass, TaskSpace};
use crate::winch::Region;

/// The result of [`run`]: the trace (if recorded) and the summary, also when
/// the run stopped on an error.
#[derive(Debug)]
pub struct RunOutput {
    /// Samples at the output interval, up to where the run stopped.
    pub trace: Trace,
    /// The summary.
    pub summary: Summary,
    /// The error that stopped the run, if any.
    pub error: Option<SimError>,
}

/// Simulate `model` and record its trace.
pub fn run(model: &Model) -> RunOutput {
    let mut rec = TraceRecorder::for_model(model);
    let mut out = run_observed(model, None, &mut rec);
    out.trace = rec.trace;
    out
}

/// Samples a trace of `model` will hold (capped), for reserving memory.
pub(super) fn trace_capacity(model: &Model) -> Option<usize> {
    let n = (model.t_end_s / model.dt_out_s).ceil();
    n.is_finite().then(|| (n as usize + 2).min(1 << 24))
}

/// Simulate `model`, reporting to `observer` (for example a
/// [`TraceRecorder`], a [`PowerRecorder`], a [`Progress`] or `()`; the
/// returned [`RunOutput::trace`] is empty). With `reference`, the
/// reference at the output samples is taken from a shared
/// [`ReferenceSamples`] table made for a model like this one (see
/// [`ReferenceSamples::fits`]); a table that does not fit stops the run
/// with [`SimError::Invalid`] before it starts.
pub fn run_observed(
    model: &Model,
    reference: Option<&ReferenceSamples>,
    observer: &mut dyn Observer,
) -> RunOutput {
    // The one place that branches on the motion pattern.
    match &model.platform {
        None => run_in(
            model,
            PointMass {
                mass_kg: model.dynamics.carrier.mass_kg,
                gravity_m_per_s2: model.dynamics.carrier.gravity_m_per_s2,
            },
            reference,
            observer,
        ),
        Some(pb) => run_in(model, pb.body.clone(), reference, observer),
    }
}

/// [`run_observed`] in the task space `S` of dimension `K`.
pub(super) fn run_in<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: S,
    reference: Option<&ReferenceSamples>,
    observer: &mut dyn Observer,
) -> RunOutput {
    let n = model.n_cables();
    let plant = model.plant();
    let elastic = matches!(plant, Plant::Elastic(_));
    let want_samples = observer.wants_samples();
    let started = match reference {
        Some(table) if !table.fits(model) => Err(SimError::Invalid(
            "the shared reference table was made for another robot, path or output grid".into(),
        )),
        _ => new_system(model, body),
    };
    let table: &[RefPoint] = reference.map_or(&[], |s| &s.points);
    let mut cursor = 0;
    let mut stats = Stats::default();
    let (result, regions0, (switches, layer_changes), t_reached, reducer) = match started {
        Err(e) => (
            Err(e),
            Vec::new(),
            (Vec::new(), Vec::new()),
            0.0,
            Reducer::for_model(model),
        ),
        Ok((mut sys, hold)) => {
            let regions0: Vec<(Region, f64)> = (0..n)
                .map(|i| {
                    let st = sys.kin().winches[i].eval_on_arc(model.theta0[i], sys.arcs[i]);
                    (st.region, st.r)
                })
                .collect();
            let mut y0 = initial_state::<S, K>(model, plant, sys.nz);
            if let Some(hold) = &hold {
                // A bumpless start: the controller's states give the
                // holding voltages as its first output.
                match &mut sys.sampled {
                    Some(sd) => model.controller.bumpless_states(hold, &mut sd.z),
                    None => {
                        let zoff = sys.zoff();
                        model
                            .controller
                            .bumpless_states(hold, &mut y0[zoff..zoff + sys.nz]);
                    }
                }
            }
            let mut t_last = 0.0;
            let mut bad_output: Option<(f64, String)> = None;
            let mut failure: Option<String> = None;
            let first = if sys.sampled.is_some() {
                sys.control_sample(0.0, &y0)
            } else {
                Ok(())
            };
            let res = first.map_err(IntegrateError::System).and_then(|()| {
                integrate_with_stats(
                    &mut sys,
                    &model.method,
                    0.0,
                    &y0,
                    model.t_end_s,
                    model.dt_out_s,
                    &mut stats,
                    |sys, t, y| {
                        // Output times only increase; the table holds them in order.
                        while cursor < table.len() && table[cursor].t < t {
                            cursor += 1;
                        }
                        sys.evaluate(t, y, table.get(cursor), true)?;
                        if !elastic {
                            sys.ev.residual = bookkeeping_residual(sys);
                        }
                        let drives = &sys.model.dynamics.drives;
                        sys.reducer.fold(t, &sys.ev, elastic, drives, true);
                        sys.reducer
                            .push_gaps(t, &sys.reference.gap, &sys.ev.theta_ref);
                        if want_samples {
                            let s = sample_of(sys, t)?;
                            if let Some(column) = non_finite_column(&s) {
                                // Stop before recording it: no output holds
                                // a non-finite value.
                                bad_output = Some((t, column));
                                return Ok(EventAction::Stop);
                            }
                            let power = (!elastic)
                                .then(|| power_balance(sys.model, &sys.body, &s, &sys.ev));
                            observer.sample_owned(s, power.as_ref());
                        }
                        t_last = t;
                        observer.progress(t);
                        if !observer.keep_going() {
                            failure = observer.failure();
                            return Ok(EventAction::Stop);
                        }
                        Ok(EventAction::Continue)
                    },
                )
            });
            let switches = std::mem::take(&mut sys.switches);
            let layer_changes = std::mem::take(&mut sys.layer_changes);
            let res = res.map_err(|e| integrate_error(model, plant, e));
            let res = match (res, bad_output, failure) {
                (Ok(_), Some((t, column)), _) => Err(SimError::Numerical(format!(
                    "{column} is not finite at t = {t:.6} s: a numerical blow-up, not a physical event (the trace stops before it); {}",
                    stiffness_hint(model)
                ))),
                (Ok(_), None, Some(msg)) => Err(SimError::Invalid(msg)),
                (res, _, _) => res,
            };
            let reducer = std::mem::replace(&mut sys.reducer, Reducer::new(0, 0.0, 0.0));
            (
                res.map(|(_, t)| t),
                regions0,
                (switches, layer_changes),
                t_last,
                reducer,
            )
        }
    };
    let mut reducer = reducer.finish();
    let interference = reducer
        .contacts
        .take()
        .map_or_else(InterferenceSummary::default, |c| c.finish());
    let (error, t_reached) = match result {
        Ok(t) => (None, t),
        Err(e) => (Some(e), t_reached),
    };
    let singularity = match &error {
        Some(SimError::Dynamics(DynamicsError::SingularTorqueMap { t, cond })) => {
            Some(Singularity {
                t_s: *t,
                cond: *cond,
            })
        }
        _ => None,
    };
    let regions: Vec<RegionTimeline> = regions0
        .iter()
        .enumerate()
        .map(|(i, &(region, r))| RegionTimeline {
            winch: i + 1,
            initial_region: region,
            initial_r_m: r,
            switches: switches
                .iter()
                .filter(|(w, _)| *w == i)
                .map(|(_, s)| *s)
                .collect(),
            layer_changes: layer_changes
                .iter()
                .filter(|(w, _)| *w == i)
                .map(|(_, c)| *c)
                .collect(),
        })
        .collect();
    let max_u_all = reducer.max_u.iter().copied().fold(0.0, f64::max);
    let t_span = reducer.last_t - reducer.t_first;
    let rms_current_a: Vec<f64> = if t_span > 0.0 {
        reducer.i2_int.iter().map(|q| (q / t_span).sqrt()).collect()
    } else {
        reducer.last_i2.iter().map(|q| q.sqrt()).collect()
    };
    let drives = &model.dynamics.drives;
    let mut summary = Summary {
        verdict: Verdict::Ok,
        verdict_reasons: Vec::new(),
        findings: Vec::new(),
        severities: model.severities,
        formulation: model.dynamics.formulation.as_str(),
        cable: model.cable.as_str(),
        plant: plant.as_str(),
        n_cables: n,
        completed: error.is_none(),
        error: error.as_ref().map(|e| e.to_string()),
        t_reached_s: t_reached,
        motion_end_s: model.trajectory.duration(),
        stopped_mid_path: t_reached < model.trajectory.duration(),
        pattern: if model.platform.is_some() {
            "3R3T"
        } else {
            "3T"
        },
        max_position_error_m: reducer.max_pos_err,
        max_orientation_error_rad: model.platform.as_ref().map(|_| reducer.max_orient_err),
        tracking_limit_rad: model.platform.as_ref().map(|pb| pb.tracking_limit_rad),
        max_position_error_xyz_m: reducer.max_pos_err_xyz,
        max_theta_error_rad: reducer.max_theta_err,
        tracking_limit_m: model.tracking_limit_m,
        tracking_lost: reducer.tracking_lost_at.is_some(),
        tracking_lost_at_s: reducer.tracking_lost_at,
        max_abs_voltage_v: reducer.max_u,
        rated_voltage_v: model.rated_voltage_v,
        voltage_margin_v: model.rated_voltage_v - max_u_all,
        time_saturated_s: reducer.time_saturated,
        saturation_intervals: reducer.saturation,
        max_abs_current_a: reducer.max_i,
        rated_current_a: model
            .dynamics
            .drives
            .iter()
            .map(|d| d.motor.rated_current_a)
            .collect(),
        current_intervals: reducer.over_current.finish(),
        rms_current_a,
        rated_continuous_current_a: drives
            .iter()
            .map(|d| d.motor.continuous_current_a())
            .collect(),
        max_motor_speed_rad_per_s: reducer.max_speed,
        rated_speed_rad_per_s: drives
            .iter()
            .map(|d| d.motor.rated_speed_rad_per_s)
            .collect(),
        speed_intervals: reducer.over_speed.finish(),
        min_tension_n: reducer.min_t,
        tension_intervals: reducer.intervals,
        time_negative_or_slack_s: reducer.bad_time,
        max_tension_n: reducer.max_t,
        tension_limits_n: reducer.limits.iter().map(|&(lo, hi)| [lo, hi]).collect(),
        tension_below_min_intervals: reducer.below_min.finish(),
        tension_above_max_intervals: reducer.above_max.finish(),
        tracking_intervals: reducer.lost.finish(),
        reference_gaps: reducer.gaps,
        region_switches: switches.len(),
        layer_changes: layer_changes.len(),
        regions,
        singularity,
        max_torque_map_cond: reducer.max_cond,
        max_constraint_residual_m: reducer.max_residual,
        interference,
        stats,
    };
    summary.judge();
    RunOutput {
        trace: Trace::default(),
        summary,
        error,
    }
}

pub(super) fn power_balance<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: &S,
    s: &Sample,
    ev: &Eval<K>,
) -> PowerBalance {
    let d = &model.dynamics;
    let mut electrical = 0.0;
    let mut losses = 0.0;
    let mut kinetic = 0.0;
    for i in 0..s.u.len() {
        let pb = d.drives[i].power(s.u[i], s.omega[i], ev.thetaddot[i], ev.m_m[i]);
        electrical += pb.electrical;
        losses += pb.resistive + pb.friction + pb.gear_loss + pb.conversion;
        kinetic += pb.kinetic_rate;
    }
    let (body_kinetic, potential) = body.energy_rates(&ev.pose, &ev.xdot, &ev.xddot);
    kinetic += body_kinetic;
    PowerBalance {
        t: s.t,
        electrical,
        losses,
        kinetic_rate: kinetic,
        potential_rate: potential,
    }
}
