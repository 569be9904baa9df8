//! The values of the command line's options: counts and seeds as a sweep
//! spec writes them, the paths gaitsweep writes, `PATH=VALUE` assignments.

use std::path::Path;

use super::CliError;

/// A count given on the command line as a TOML file would write it: `3950`
/// or `4e3` (a whole float below 9e15, as a dotted-path setting takes); the
/// command checks its range and names the limit.
pub(super) fn whole_number(text: &str) -> Result<usize, NotWhole> {
    if let Ok(n) = text.parse::<usize>() {
        return Ok(n);
    }
    match text.parse::<f64>() {
        Ok(f) if f.fract() == 0.0 && (0.0..9.0e15).contains(&f) => Ok(f as usize),
        _ => Err(NotWhole),
    }
}

/// A seed given on the command line: 0 to 2^63 - 1, the range of a sweep
/// spec's `seed` (a TOML integer) and of the seeds a sweep's jobs get, so
/// that every seed gaitsweep takes can be written in a spec and read back
/// from a table as a signed integer.
pub fn seed_value(text: &str) -> Result<u64, BadSeed> {
    match text.trim().parse::<u64>() {
        Ok(n) if n <= i64::MAX as u64 => Ok(n),
        Ok(_) => Err(BadSeed::TooLarge),
        Err(_) => Err(BadSeed::NotANumber),
    }
}

/// A command-line seed out of range (clap prefixes the option and the value).
#[derive(Debug, thiserror::Error)]
pub enum BadSeed {
    #[error("must be at most 9223372036854775807 (2^63 - 1), as a sweep spec's `seed`")]
    TooLarge,
    #[error("a seed is a whole number from 0 to 9223372036854775807 (2^63 - 1)")]
    NotANumber,
}

/// A command-line count that is not a whole number (clap prefixes the
/// option and the value).
#[derive(Debug, thiserror::Error)]
#[error("a whole number is needed, like 3950 or 4e3")]
pub struct NotWhole;

/// Refuses a path the user gives for gaitsweep to write (a folder or file
/// name) that is not UTF-8 or holds a control character: it would become a
/// name no one can type, and the hints printed with it would be wrong.
pub fn check_path_text(what: &str, p: &Path) -> Result<(), CliError> {
    match p.to_str() {
        Some(t) if !t.contains(char::is_control) => Ok(()),
        _ => Err(CliError::input(format!(
            "{what} {:?}: a path gaitsweep writes must be UTF-8 without control characters",
            p.display().to_string()
        ))),
    }
}

/// Splits `PATH=VALUE` (`--set`) or `COLUMN=VALUE` (`--curve`).
pub fn split_assignment<'a>(option: &str, s: &'a str) -> Result<(&'a str, &'a str), CliError> {
    let form = if option == "--curve" || option == "--where" {
        "COLUMN=VALUE, e.g. learner.learning_rate=1e-4"
    } else {
        "PATH=VALUE, e.g. learner.learning_rate=5e-4"
    };
    s.split_once('=')
        .map(|(p, v)| (p.trim(), v.trim()))
        .filter(|(p, v)| !p.is_empty() && !v.is_empty())
        .ok_or_else(|| CliError::input(format!("{option} `{s}`: expected {form}")))
}
