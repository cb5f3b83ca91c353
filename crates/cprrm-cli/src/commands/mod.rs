//! The subcommands of `cprrm` that live in the library, so that they can be
//! tested and reused; `main.rs` only dispatches to them.

pub mod animate;
pub mod import;
pub mod interference;
pub mod optimize;
pub mod platform_workspace;
pub mod pose;
pub mod scenario;
pub mod sweep;
pub mod workspace;
pub mod workspace_metrics;
