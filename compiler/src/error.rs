//! Errors of the back end that are not user errors.
//!
//! [`InternalError`] means the compiler itself is wrong (a verified program that
//! Cranelift rejects, say); [`BufferError`] means a caller passed buffers that do not
//! match a kernel's [`crate::ir::Layout`]. Neither can be caused by law text.

use std::fmt;

/// A bug in the compiler, with enough context to find it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InternalError {
    /// What was being done and what went wrong.
    pub context: String,
}

impl InternalError {
    /// An internal error described by `context`.
    pub fn new(context: impl Into<String>) -> InternalError {
        InternalError {
            context: context.into(),
        }
    }
}

impl fmt::Display for InternalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "internal compiler error: {}", self.context)
    }
}

impl std::error::Error for InternalError {}

/// A kernel buffer whose length does not match the layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BufferError {
    /// Which buffer was wrong.
    pub buffer: crate::ir::Buffer,
    /// The length the layout asks for.
    pub expected: usize,
    /// The length the caller passed.
    pub got: usize,
}

impl BufferError {
    /// Checks the three buffer lengths against `layout`, inputs first.
    pub fn check(
        layout: &crate::ir::Layout,
        inputs: usize,
        state: usize,
        outputs: usize,
    ) -> Result<(), BufferError> {
        use crate::ir::Buffer;
        let want = [
            (Buffer::Input, layout.input_len as usize, inputs),
            (Buffer::State, layout.state_len as usize, state),
            (Buffer::Output, layout.output_len as usize, outputs),
        ];
        for (buffer, expected, got) in want {
            if expected != got {
                return Err(BufferError {
                    buffer,
                    expected,
                    got,
                });
            }
        }
        Ok(())
    }
}

impl fmt::Display for BufferError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self.buffer {
            crate::ir::Buffer::Input => "inputs",
            crate::ir::Buffer::State => "state",
            crate::ir::Buffer::Output => "outputs",
        };
        write!(
            f,
            "the {name} buffer has {} words but the kernel's layout needs {}",
            self.got, self.expected
        )
    }
}

impl std::error::Error for BufferError {}
