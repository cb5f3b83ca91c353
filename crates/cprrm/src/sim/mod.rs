//! The closed loop, the [`Trace`] it records and the run [`Summary`].
//!
//! [`run`] integrates the closed loop (plant + controller along the
//! reference) for a robot with any number `n` of cables. The plant is one of
//! three ([`Plant`]); its state comes first in the ODE state, the controller
//! states `z` last:
//!
//! - [`Plant::WinchAngles`]: rigid cables with the winch angles as state,
//!   `[theta, thetadot, z]` (`model.md` section 4; 3 cables, square `A`; the
//!   literal eq. (41) map needs it);
//! - [`Plant::Carrier`]: rigid cables in carrier coordinates,
//!   `[p, pdot, z]`, any `n >= 3` (`model.md` section 9);
//! - [`Plant::Elastic`]: elastic cables, `[theta, thetadot, p, pdot, z]`,
//!   any `n`.
//!
//! The drum arc of each winch is held fixed over a step; arc junctions are
//! integration events (`model.md` section 4), so one-sided derivatives are
//! used on each side. What a run records goes through [`Observer`]s: the
//! trace, the summary's reductions, progress and the power balance.
//!
//! One run, file by file: [`Model`] says what is simulated (`model`), the
//! initial state comes from [`Start`] (`start`), the reference is solved in
//! winch coordinates (`reference`), the closed loop is a hybrid system
//! (`closed_loop`) that [`run`] integrates (`run`); [`Observer`]s record it
//! (`observe`, `trace`), reductions make the [`Summary`] (`reduce`,
//! `summary`) and the [`Verdict`] judges it (`verdict`); errors are
//! [`SimError`] (`error`).

mod closed_loop;
mod error;
mod model;
mod observe;
mod reduce;
mod reference;
mod run;
mod start;
mod summary;
mod trace;
mod verdict;

pub use closed_loop::*;
pub use error::*;
pub use model::*;
pub use observe::*;
use reduce::*;
pub use reference::*;
pub use run::*;
pub use start::*;
pub use summary::*;
pub use trace::*;
pub use verdict::*;

#[cfg(test)]
pub(crate) mod tests;
