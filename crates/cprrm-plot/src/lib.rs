//! Figures and reports of CPRRM runs, as a library shared by the `cprrm`
//! command-line tool and the Python package.
//!
//! - [`figures`]: the paper's time plots of a run (or a comparison of runs),
//!   a sketch of the robot, and generic line plots and heatmaps, each written
//!   as SVG and PNG files or rendered to bytes
//!   ([`figures::render_run_figures`]).
//! - [`report`]: one self-contained HTML page per run or sweep.
//! - [`animate`]: the robot in motion, as an HTML player (in the report and
//!   alone) and as an animated GIF.
//! - [`output`]: atomic file writes, output directories and `trace.csv`.
//!
//! The fonts (DejaVu Sans, see `assets/LICENSE-DejaVu.txt`) are bundled, so
//! the pictures are the same on every machine.
#![warn(missing_docs)]

pub mod animate;
pub mod figures;
pub mod output;
pub mod report;
