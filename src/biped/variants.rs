//! The configurations a sweep's preset or protocol axis builds its jobs
//! from, and the summary's columns over all of them.
//!
//! A `preset` or `protocol` axis (or both) replaces that part of the recipe
//! the base is composed from (`crate::config::Recipe`): each value, or
//! combination of values, is a variant, composed like the base (preset,
//! configuration file, protocol, `[set]`) with the axis's name in place of
//! the base's. A job's configuration is its variant's with the job's other
//! values set.
//!
//! Protocols name their phases, and the phases name summary columns, so
//! the summary of a protocol axis has the union of the variants' columns:
//! every column of the base, and those of each variant that the base lacks,
//! each placed after the column it follows in its own protocol (a variant's
//! `split1.*` after the base's `tied.*`). A job's row is null in the columns
//! its own protocol does not have. The union rather than a refusal of
//! protocols whose phases differ: the phases they share (`baseline`, `tied`,
//! `washout` of `classic-split` and `split-savings`) are compared in one
//! column, and a column of one protocol's phase is null, not a wrong value,
//! in another's rows.

use crate::config::{Config, VariantError};
use crate::sweep::ColumnSpec;

/// One variant: the names it puts in place of the base's preset and
/// protocol (`None`: the base's), and its configuration, or why it could
/// not be composed.
#[derive(Debug, Clone)]
pub struct Variant {
    pub preset: Option<String>,
    pub protocol: Option<String>,
    pub config: Result<Config, VariantError>,
}

impl Variant {
    /// The name this variant gives `part` (`preset` or `protocol`).
    pub fn name_of(&self, part: &str) -> Option<&str> {
        match part {
            "preset" => self.preset.as_deref(),
            "protocol" => self.protocol.as_deref(),
            _ => None,
        }
    }

    /// Whether this is the variant of a job whose values name `preset` and
    /// `protocol` (`None`: the job has no such axis).
    pub fn is_for(&self, preset: Option<&str>, protocol: Option<&str>) -> bool {
        self.preset.as_deref() == preset && self.protocol.as_deref() == protocol
    }
}

/// The union of column lists, the first list's order kept and each later
/// list's new columns placed after the column they follow in that list
/// (first if they lead it).
pub fn union(lists: &[Vec<ColumnSpec>]) -> Vec<ColumnSpec> {
    let mut out: Vec<ColumnSpec> = lists.first().cloned().unwrap_or_default();
    for list in lists.iter().skip(1) {
        let mut after: Option<usize> = None;
        for c in list {
            match out.iter().position(|o| o.name == c.name) {
                Some(p) => after = Some(p),
                None => {
                    let at = after.map_or(0, |p| p + 1);
                    out.insert(at, c.clone());
                    after = Some(at);
                }
            }
        }
    }
    out
}

/// The base configuration and its variants as one TOML text (what a sweep
/// folder's manifest keeps as `base_config`, and its identity hashes): the
/// base's own text when there are no variants, else the base's table with a
/// `[[variants]]` list of `{ preset, protocol, config }` (the names a variant
/// gives, and its configuration).
pub fn describe(base: &Config, variants: &[Variant]) -> String {
    let built: Vec<(&Variant, &Config)> = variants.iter().filter_map(|v| Some((v, v.config.as_ref().ok()?))).collect();
    if built.is_empty() {
        return base.to_toml();
    }
    let mut t = toml::Table::try_from(base).expect("config serializes");
    let list = built
        .iter()
        .map(|(v, c)| {
            let mut entry = toml::Table::new();
            if let Some(p) = &v.preset {
                entry.insert("preset".into(), toml::Value::String(p.clone()));
            }
            if let Some(p) = &v.protocol {
                entry.insert("protocol".into(), toml::Value::String(p.clone()));
            }
            entry.insert("config".into(), toml::Value::Table(toml::Table::try_from(c).expect("config serializes")));
            toml::Value::Table(entry)
        })
        .collect();
    t.insert("variants".into(), toml::Value::Array(list));
    toml::to_string(&t).expect("a table serializes")
}

/// What [`read_description`] cannot read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the base configuration: {0}")]
pub struct DescriptionError(pub String);

/// The base configuration and variants of a [`describe`] text.
pub fn read_description(text: &str) -> Result<(Config, Vec<Variant>), DescriptionError> {
    let bad = |e: &dyn std::fmt::Display| DescriptionError(e.to_string());
    let mut t: toml::Table = toml::from_str(text).map_err(|e| bad(&e))?;
    let list = match t.remove("variants") {
        None => Vec::new(),
        Some(toml::Value::Array(list)) => list,
        Some(_) => return Err(DescriptionError("`variants` must be a list of tables".into())),
    };
    let base: Config = t.try_into().map_err(|e| bad(&e))?;
    let mut variants = Vec::new();
    for entry in list {
        let toml::Value::Table(mut entry) = entry else {
            return Err(DescriptionError("a variant must be a table".into()));
        };
        let mut name = |key: &str| match entry.remove(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s)),
            Some(v) => Err(DescriptionError(format!("a variant's `{key}` = {v}: must be a name"))),
        };
        let (preset, protocol) = (name("preset")?, name("protocol")?);
        let config: Config = match entry.remove("config") {
            Some(c) => c.try_into().map_err(|e| bad(&e))?,
            None => return Err(DescriptionError("a variant without its `config`".into())),
        };
        variants.push(Variant { preset, protocol, config: Ok(config) });
    }
    Ok((base, variants))
}

/// Only the base configuration of a [`describe`] text (what a report of
/// the base's settings reads).
pub fn base_of_description(text: &str) -> Result<Config, DescriptionError> {
    read_description(text).map(|(base, _)| base)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::ColumnKind;

    fn cols(names: &[&str]) -> Vec<ColumnSpec> {
        names.iter().map(|n| ColumnSpec::new(*n, ColumnKind::F64)).collect()
    }

    fn names(c: &[ColumnSpec]) -> Vec<&str> {
        c.iter().map(|c| c.name.as_str()).collect()
    }

    #[test]
    fn the_union_keeps_the_first_order_and_places_new_columns_after_their_predecessor() {
        let classic = cols(&["fell", "tied.a", "split.a", "washout.a", "tied.b", "split.b", "washout.b"]);
        let savings = cols(&["fell", "tied.a", "split1.a", "washout.a", "split2.a", "tied.b", "split1.b", "washout.b"]);
        let u = union(&[classic.clone(), savings]);
        assert_eq!(
            names(&u),
            [
                "fell",
                "tied.a",
                "split1.a",
                "split.a",
                "washout.a",
                "split2.a",
                "tied.b",
                "split1.b",
                "split.b",
                "washout.b"
            ]
        );
        assert_eq!(union(std::slice::from_ref(&classic)), classic);
        assert_eq!(names(&union(&[cols(&["b"]), cols(&["a", "b"])])), ["a", "b"]);
    }

    #[test]
    fn a_description_without_variants_is_the_base_and_with_them_reads_back() {
        let base = Config::default();
        assert_eq!(describe(&base, &[]), base.to_toml());
        let savings =
            Config { protocol: crate::protocol::Protocol::preset("split-savings").unwrap(), ..Config::default() };
        let failed =
            Variant { preset: None, protocol: Some("nope".into()), config: Err(VariantError("unknown".into())) };
        let v =
            vec![Variant { preset: None, protocol: Some("split-savings".into()), config: Ok(savings.clone()) }, failed];
        let text = describe(&base, &v);
        let (b, read) = read_description(&text).unwrap();
        assert_eq!(b, base);
        assert_eq!(read.len(), 1, "a variant that did not compose is not described");
        assert_eq!((read[0].protocol.as_deref(), read[0].config.as_ref().unwrap()), (Some("split-savings"), &savings));
        assert_eq!(describe(&b, &read), text, "the text round-trips");
        assert_eq!(base_of_description(&text).unwrap(), base);
        assert!(read_description("variants = 3\n").unwrap_err().to_string().contains("must be a list"));
    }
}
