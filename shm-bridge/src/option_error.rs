//! A command-line value outside what its option accepts, named by the option (one type for the
//! three programs and the rig's options).

/// `--name: must be REQUIREMENT, got VALUE`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{option}: must be {requirement}, got {value}")]
pub struct OptionError {
    /// The option, as on the command line (`--rate-hz`).
    pub option: &'static str,
    /// What it accepts (`in [1, 100000]`, `finite`).
    pub requirement: &'static str,
    /// What it was given.
    pub value: String,
}

impl OptionError {
    /// `value` of `option` is not `requirement`.
    pub fn new(option: &'static str, requirement: &'static str, value: impl ToString) -> Self {
        OptionError {
            option,
            requirement,
            value: value.to_string(),
        }
    }
}
