//! The crate's one error type.
//!
//! Every message names the field (or the file) at fault and, for a value out of range, the
//! allowed range, so that the bindings can pass it to the user as one line.

/// What can go wrong in building or restoring a mixture or an engine.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// A parameter outside its allowed range (a mixture, an engine configuration).
    #[error("{0}")]
    Invalid(String),
    /// A saved state that cannot be restored (truncated, corrupt, of another format).
    #[error("{0}")]
    Checkpoint(String),
}

/// `Result` with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
