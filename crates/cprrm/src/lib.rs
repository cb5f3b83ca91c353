//! cprrm: cable-suspended parallel robot with two-cylinder winches.
#![warn(missing_docs)]

pub mod actuator;
pub mod control;
pub mod dynamics;
pub mod geometry;
pub mod integrate;
pub mod kinematics;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod trajectory;
pub mod winch;
pub mod workspace;
