//! How a command's job configuration is put together: `--preset`,
//! `--config`, `--protocol` and `--set`.

use std::path::PathBuf;

use clap::Args;

use super::{CliError, split_assignment};
use crate::config::{Config, ConfigError, Recipe};

/// How a job's configuration is put together: preset, then config file,
/// then protocol, then `--set`.
#[derive(Args, Clone, Default)]
pub struct ConfigArgs {
    /// Configuration TOML, on top of the preset.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Configuration preset: reference (2024 defaults) or seed2021.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Protocol: a built-in name (classic-split, ...) or a protocol TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    pub protocol: Option<String>,
    /// Set one setting by dotted path, e.g. learner.learning_rate=5e-4 (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
}

impl ConfigArgs {
    /// The configuration these arguments describe.
    pub fn resolve(&self) -> Result<Config, CliError> {
        let mut set = Vec::new();
        for s in &self.set {
            let (path, text) = split_assignment("--set", s)?;
            let value = crate::paths::parse_value(text).map_err(|source| ConfigError::Type {
                path: path.to_string(),
                value: text.to_string(),
                source: Box::new(source),
            })?;
            set.push((path.to_string(), value));
        }
        let recipe = Recipe {
            preset: self.preset.as_deref(),
            file: self.config.as_deref(),
            protocol: self.protocol.as_deref(),
            set: &set,
        };
        Config::compose(&recipe).map_err(|e| CliError::input(e.to_string()))
    }
}
