//! Library part of the cprrm command-line tool: the subcommands, and (from
//! the `cprrm-plot` crate, re-exported here) figures, report and output
//! helpers.
//!
//! - [`figures`]: the paper's time plots of a run (or a comparison of runs),
//!   a sketch of the robot, and generic line plots and heatmaps, each written
//!   as SVG and PNG.
//! - [`report`]: one self-contained HTML page per run or sweep.
//! - [`animate`]: the robot in motion (HTML player and GIF).
//! - [`output`]: atomic file writes and output directories.
#![warn(missing_docs)]
// The doc comments of the commands' options are their `--help` texts, which
// write units as `[m]`, `[s]`, `[N]`: rustdoc would take those for links,
// and escaping them would print the backslashes in `--help`.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod commands;
pub use cprrm_plot::{animate, figures, output, report};
