//! The servo level of NIST TN 1255: cyclic modules that never wait for each other.
//!
//! - [`packet`]: latest-value data packets between modules (one writer, many readers).
//! - [`interfaces`] and [`status`]: the note's interface records (§3–§7).
//! - [`job_assignment`], [`planning`], [`execution`]: the three task-decomposition modules.
//! - [`world_model`]: robot models, kinematics and dynamics (§7.2).
//! - [`sim`]: the simulated plant the laws are tried on, deliberately not the world model.

pub mod execution;
pub mod interfaces;
pub mod job_assignment;
pub mod packet;
pub mod planning;
pub mod recorder;
pub mod scenario;
pub mod schedule;
pub mod servo;
pub mod sim;
pub mod status;
pub mod world_model;
