//! What a run records goes through [`Observer`]s: the trace, the power
//! balance, progress.

use super::*;

/// Instantaneous power terms of a rigid-cable sample \[W\], for checking the
/// power balance: electrical input = resistive + friction + gear loss +
/// kinetic-energy rate (drives and carrier) + potential-energy rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerBalance {
    /// Time \[s\].
    pub t: f64,
    /// `sum u i` \[W\].
    pub electrical: f64,
    /// Resistive, friction and gear losses \[W\].
    pub losses: f64,
    /// Rate of kinetic energy of drives and carrier \[W\].
    pub kinetic_rate: f64,
    /// Rate of potential energy `m g zdot` \[W\].
    pub potential_rate: f64,
}

impl PowerBalance {
    /// `electrical - (losses + kinetic_rate + potential_rate)` \[W\].
    pub fn residual(&self) -> f64 {
        self.electrical - (self.losses + self.kinetic_rate + self.potential_rate)
    }
}

/// What a run reports as it goes, besides its summary: the trace, progress,
/// the power balance. Every method has a no-op default, and `()` observes
/// nothing; a pair `(A, B)` observes with both.
pub trait Observer {
    /// Whether [`Observer::sample`] wants full samples (building them costs
    /// a little at every output time).
    fn wants_samples(&self) -> bool {
        false
    }

    /// A recorded sample and, for rigid cables, its power balance (`None`
    /// for elastic cables, whose stored elastic energy it does not count).
    fn sample(&mut self, _sample: &Sample, _power: Option<&PowerBalance>) {}

    /// [`Observer::sample`] with the sample given away (the trace recorder
    /// keeps it without a copy). The default lends it to
    /// [`Observer::sample`].
    fn sample_owned(&mut self, sample: Sample, power: Option<&PowerBalance>) {
        self.sample(&sample, power);
    }

    /// The simulated time \[s\] reached at each output sample.
    fn progress(&mut self, _t: f64) {}

    /// Whether the run should go on; asked after each output sample (after
    /// [`Observer::progress`]). Returning `false` ends the run there, as a
    /// completed run of the time reached (`Summary::t_reached_s`): a way for
    /// a front end to abort (Ctrl-C, an error in a user callback). The
    /// default always goes on.
    fn keep_going(&self) -> bool {
        true
    }

    /// Why the observer could not go on (a trace recorder out of memory):
    /// asked when [`Observer::keep_going`] said no, it turns the end of the
    /// run into a failure with this message. The default: none.
    fn failure(&self) -> Option<String> {
        None
    }
}

impl Observer for () {}

impl<A: Observer, B: Observer> Observer for (A, B) {
    fn wants_samples(&self) -> bool {
        self.0.wants_samples() || self.1.wants_samples()
    }
    fn sample(&mut self, sample: &Sample, power: Option<&PowerBalance>) {
        self.0.sample(sample, power);
        self.1.sample(sample, power);
    }
    fn sample_owned(&mut self, sample: Sample, power: Option<&PowerBalance>) {
        // The second observer gets the sample itself: put a recorder last.
        if self.0.wants_samples() {
            self.0.sample(&sample, power);
        }
        self.1.sample_owned(sample, power);
    }
    fn progress(&mut self, t: f64) {
        self.0.progress(t);
        self.1.progress(t);
    }
    fn keep_going(&self) -> bool {
        self.0.keep_going() && self.1.keep_going()
    }
    fn failure(&self) -> Option<String> {
        self.0.failure().or_else(|| self.1.failure())
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn wants_samples(&self) -> bool {
        (**self).wants_samples()
    }
    fn sample(&mut self, sample: &Sample, power: Option<&PowerBalance>) {
        (**self).sample(sample, power);
    }
    fn sample_owned(&mut self, sample: Sample, power: Option<&PowerBalance>) {
        (**self).sample_owned(sample, power);
    }
    fn progress(&mut self, t: f64) {
        (**self).progress(t);
    }
    fn keep_going(&self) -> bool {
        (**self).keep_going()
    }
    fn failure(&self) -> Option<String> {
        (**self).failure()
    }
}

/// Records the [`Trace`]. Its memory grows by fallible reservations: a
/// trace that does not fit in memory ends the run as failed (see
/// [`Observer::failure`]) instead of aborting the process.
#[derive(Debug, Default)]
pub struct TraceRecorder {
    /// The samples so far.
    pub trace: Trace,
    /// Samples that could not be allocated (`Some(len)` once it failed).
    pub(super) failed_at: Option<usize>,
}

impl TraceRecorder {
    /// A recorder with room for the trace of `model` reserved up front
    /// (capped at 2^24 samples); if that cannot be allocated, the run fails
    /// at its first sample with the size named.
    pub fn for_model(model: &Model) -> Self {
        let mut rec = Self::default();
        if let Some(n) = trace_capacity(model) {
            if rec.trace.samples.try_reserve_exact(n).is_err() {
                rec.failed_at = Some(n);
            }
        }
        rec
    }

    /// Room for more samples; `false` (and the failure noted) when the
    /// memory cannot be had.
    #[cold]
    pub(super) fn grow(&mut self) -> bool {
        if self.failed_at.is_some() {
            return false;
        }
        let v = &mut self.trace.samples;
        let more = v.len().max(1024);
        if v.try_reserve(more).is_err() {
            self.failed_at = Some(v.len() + more);
            return false;
        }
        true
    }
}

impl Observer for TraceRecorder {
    fn wants_samples(&self) -> bool {
        true
    }
    fn sample(&mut self, sample: &Sample, _power: Option<&PowerBalance>) {
        let v = &self.trace.samples;
        if v.len() < v.capacity() || self.grow() {
            self.trace.samples.push(sample.clone());
        }
    }
    fn sample_owned(&mut self, sample: Sample, _power: Option<&PowerBalance>) {
        // A failed recorder has len == capacity, so `grow` says no again.
        let v = &self.trace.samples;
        if v.len() < v.capacity() || self.grow() {
            self.trace.samples.push(sample);
        }
    }
    fn keep_going(&self) -> bool {
        self.failed_at.is_none()
    }
    fn failure(&self) -> Option<String> {
        self.failed_at.map(|n| {
            format!(
                "the trace does not fit in memory: {n} samples of {} bytes ({:.0} MiB) could not be allocated; raise simulation.output_interval_s or lower simulation.duration_s",
                std::mem::size_of::<Sample>(),
                (n as f64 * std::mem::size_of::<Sample>() as f64) / (1u64 << 20) as f64
            )
        })
    }
}

/// Records the power balance at every output sample (rigid cables).
#[derive(Debug, Default)]
pub struct PowerRecorder {
    /// The balances so far.
    pub balance: Vec<PowerBalance>,
}

impl Observer for PowerRecorder {
    fn wants_samples(&self) -> bool {
        true
    }
    fn sample(&mut self, _sample: &Sample, power: Option<&PowerBalance>) {
        if let Some(p) = power {
            self.balance.push(*p);
        }
    }
}

/// Calls a function with the simulated time \[s\] at each output sample (for
/// progress bars).
pub struct Progress<F: FnMut(f64)>(pub F);

impl<F: FnMut(f64)> Observer for Progress<F> {
    fn progress(&mut self, t: f64) {
        (self.0)(t);
    }
}
