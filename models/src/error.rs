//! Errors in model construction: unknown names and keys, bad values.

use thiserror::Error;

/// Why a model could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// No model of that name.
    #[error("unknown model '{name}' (known: {known})")]
    UnknownModel {
        /// Requested name.
        name: String,
        /// Known names, comma separated.
        known: String,
    },
    /// A `--set` key the model does not have.
    #[error("model '{model}' has no parameter '{key}' (known: {known})")]
    UnknownKey {
        /// Model name.
        model: String,
        /// The key.
        key: String,
        /// Known keys, comma separated.
        known: String,
    },
    /// A value that does not parse or is out of range.
    #[error("invalid value for '{key}': {reason}")]
    InvalidValue {
        /// The key.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// Values that are each in range but together are not (for example a
    /// product of parameters that overflows).
    #[error("invalid combination of {keys}: {reason}")]
    Combination {
        /// The keys involved, comma separated.
        keys: String,
        /// What is wrong.
        reason: String,
    },
}
