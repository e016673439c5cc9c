//! servolaw's middle and back end: [`servolaw_lang::checked::CheckedLaw`] → scalar
//! [`ir::Program`] → op counts and budget → interpreter or Cranelift kernel.
//!
//! The compiler only accepts checked laws, so it never reports user errors except
//! budget overruns, which are a property of the lowered code.

pub mod ir;
