//! servolaw's middle and back end: [`servolaw_lang::checked::CheckedLaw`] → scalar
//! [`ir::Program`] → op counts and budget → interpreter or Cranelift kernel.
//!
//! The compiler only accepts checked laws, so it never reports user errors except
//! budget overruns, which are a property of the lowered code.

pub mod branches;
pub mod budget;
pub mod counts;
pub mod error;
pub mod interp;
pub mod ir;
pub mod jit;
pub mod kernel;
pub mod lower;
pub mod passes;
pub mod pipeline;
pub mod report;
pub mod target;
pub mod values;
pub mod verify;

pub use error::{BufferError, InternalError};
pub use interp::Interpreter;
pub use jit::Tier;
pub use kernel::{Backend, Executable, Kernel};
pub use passes::optimize;
pub use verify::verify;
