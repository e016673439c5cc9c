//! servolaw's front end: law text → [`checked::CheckedLaw`].
//!
//! The pipeline is `parser` (text → [`ast::File`]), then `check` (names, shapes,
//! spaces, port classes → [`checked::CheckedLaw`]). Both report [`diagnostic::Diagnostic`]s
//! and never panic on any input. lang knows nothing of the IR or of Cranelift.

pub mod ast;
pub mod checked;
pub mod diagnostic;
pub mod span;
pub mod types;
