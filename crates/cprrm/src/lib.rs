//! cprrm: cable-suspended parallel robot with two-cylinder winches.
#![warn(missing_docs)]

pub mod winch;
pub mod sim;
