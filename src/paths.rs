//! Dotted paths into any serde-serializable settings (`learner.learning_rate`,
//! `protocol.phases.2.belt1`): list, read and set numeric or boolean leaves
//! through their TOML form.
//!
//! The errors say what is wrong with the value, not which path it was for:
//! the caller (the configuration) names the path and the value, and suggests
//! the nearest path for an unknown one.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Why a path could not be set (or a value not read); `Display` is what
/// follows "`path` = value: " in the message the user reads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// No setting has this path.
    #[error("unknown setting")]
    Unknown,
    /// An integer setting given a fraction (or a number too large to be exact).
    #[error("must be an integer")]
    NotInteger,
    /// An integer setting given a whole number beyond 9e15, past which a
    /// float no longer holds every integer exactly.
    #[error("must be an integer of magnitude below 9e15 (no setting needs more)")]
    IntegerTooLarge,
    /// A boolean setting given something else.
    #[error("must be true or false")]
    NotBoolean,
    /// A numeric setting given something else.
    #[error("must be a number")]
    NotNumber,
    /// The path names a table, a list or a text setting.
    #[error("not a number or boolean setting")]
    NotNumberOrBooleanSetting,
    /// The settings refuse the converted value (e.g. a negative count).
    #[error("does not fit the setting ({})", .0.message())]
    DoesNotFit(toml::de::Error),
    /// Command-line text that is not a TOML value.
    #[error("`{0}` is not a number or boolean")]
    NotAValue(String),
}

/// Parses a command-line value as a TOML value (`1e-3`, `30`, `true`,
/// `"rls"`); a bare word (letters, digits, `-`, `_`) is a name: the string
/// `rls`, as a sweep's `--set` reads it.
pub fn parse_value(text: &str) -> Result<toml::Value, PathError> {
    #[derive(serde::Deserialize)]
    struct V {
        v: toml::Value,
    }
    let t = text.trim();
    match toml::from_str::<V>(&format!("v = {t}")) {
        Ok(v) => Ok(v.v),
        Err(_) if is_bare_name(t) => Ok(toml::Value::String(t.to_string())),
        Err(_) => Err(PathError::NotAValue(t.to_string())),
    }
}

/// Whether `text` is a bare name: letters, digits, `-` and `_`, at least one.
pub fn is_bare_name(text: &str) -> bool {
    !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || "-_".contains(c))
}

/// All numeric and boolean leaves under `v`, as dotted paths.
pub fn leaves(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    let join = |k: &str| {
        if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") }
    };
    match v {
        toml::Value::Table(t) => t.iter().for_each(|(k, v)| leaves(v, &join(k), out)),
        toml::Value::Array(a) => a.iter().enumerate().for_each(|(i, v)| leaves(v, &join(&i.to_string()), out)),
        toml::Value::Integer(_) | toml::Value::Float(_) | toml::Value::Boolean(_) => out.push(prefix.to_string()),
        _ => {}
    }
}

/// The type of a leaf that may be absent (an unset option).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeafKind {
    Integer,
    Float,
    Boolean,
}

impl LeafKind {
    /// `value` as this kind (an integer given for a float leaf becomes a
    /// float), for a value already accepted by `set`.
    pub fn coerce(self, value: &toml::Value) -> toml::Value {
        match (self, value) {
            (LeafKind::Float, toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
            (LeafKind::Integer, toml::Value::Float(f)) if f.fract() == 0.0 => toml::Value::Integer(*f as i64),
            _ => value.clone(),
        }
    }

    /// A value of this kind standing in for the absent leaf, so that a value
    /// given for it is converted as for a present one.
    fn placeholder(self) -> toml::Value {
        match self {
            LeafKind::Integer => toml::Value::Integer(0),
            LeafKind::Float => toml::Value::Float(f64::NAN),
            LeafKind::Boolean => toml::Value::Boolean(false),
        }
    }
}

/// A leaf that may be absent from the serialized settings (an `Option`, or
/// a field skipped at its default) and can still be set by its path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OptionalLeaf {
    pub path: String,
    pub kind: LeafKind,
}

impl OptionalLeaf {
    pub fn new(path: impl Into<String>, kind: LeafKind) -> Self {
        OptionalLeaf { path: path.into(), kind }
    }
}

fn slot<'a>(root: &'a mut toml::Value, path: &str, absent: Option<LeafKind>) -> Option<&'a mut toml::Value> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = root;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        cur = match cur {
            toml::Value::Table(t) => {
                if let (true, Some(kind)) = (last, absent)
                    && !t.contains_key(*part)
                {
                    t.insert(part.to_string(), kind.placeholder());
                }
                t.get_mut(*part)?
            }
            toml::Value::Array(a) => a.get_mut(part.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// The value at `path`.
pub fn get<T: Serialize>(settings: &T, path: &str) -> Option<toml::Value> {
    let mut v = toml::Value::try_from(settings).ok()?;
    let s = slot(&mut v, path, None)?;
    match s {
        toml::Value::Integer(_) | toml::Value::Float(_) | toml::Value::Boolean(_) => Some(s.clone()),
        _ => None,
    }
}

/// A copy of `settings` with the leaf at `path` set to `value`, converted to
/// the leaf's type (an integral float for an integer, an integer for a
/// float). `optional` lists the leaves that may be absent (unset options).
pub fn set<T: Serialize + DeserializeOwned>(
    settings: &T,
    path: &str,
    value: toml::Value,
    optional: &[OptionalLeaf],
) -> Result<T, PathError> {
    set_many(settings, &[(path.to_string(), value)], optional).map_err(|(_, e)| e)
}

/// [`set`] for several paths with one conversion; the error names the path.
pub fn set_many<T: Serialize + DeserializeOwned>(
    settings: &T,
    assignments: &[(String, toml::Value)],
    optional: &[OptionalLeaf],
) -> Result<T, (String, PathError)> {
    let mut root = toml::Value::try_from(settings).expect("settings serialize");
    for (path, value) in assignments {
        assign(&mut root, path, value.clone(), optional).map_err(|e| (path.clone(), e))?;
    }
    let last = assignments.last().map_or(String::new(), |(p, _)| p.clone());
    root.try_into().map_err(|e: toml::de::Error| (last, PathError::DoesNotFit(e)))
}

fn assign(root: &mut toml::Value, path: &str, value: toml::Value, optional: &[OptionalLeaf]) -> Result<(), PathError> {
    let absent = optional.iter().find(|o| o.path == path).map(|o| o.kind);
    let leaf = slot(root, path, absent).ok_or(PathError::Unknown)?;
    let converted = match (&*leaf, &value) {
        (toml::Value::Float(_), toml::Value::Float(_)) => value,
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
        (toml::Value::Integer(_), toml::Value::Integer(_)) => value,
        (toml::Value::Integer(_), toml::Value::Float(f)) => {
            if f.fract() == 0.0 && f.abs() < 9.0e15 {
                toml::Value::Integer(*f as i64)
            } else if f.fract() == 0.0 {
                return Err(PathError::IntegerTooLarge);
            } else {
                return Err(PathError::NotInteger);
            }
        }
        (toml::Value::Boolean(_), toml::Value::Boolean(_)) => value,
        // A name given to a number or boolean (names are for settings that take them).
        (toml::Value::Integer(_) | toml::Value::Float(_) | toml::Value::Boolean(_), toml::Value::String(name)) => {
            return Err(PathError::NotAValue(name.clone()));
        }
        (toml::Value::Boolean(_), _) => return Err(PathError::NotBoolean),
        (toml::Value::Integer(_) | toml::Value::Float(_), _) => return Err(PathError::NotNumber),
        _ => return Err(PathError::NotNumberOrBooleanSetting),
    };
    *leaf = converted;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
    struct Settings {
        rate: f64,
        count: u32,
        on: bool,
        name: String,
        strides: Option<usize>,
        #[serde(skip_serializing_if = "Option::is_none")]
        on_later: Option<bool>,
    }

    fn settings() -> Settings {
        Settings { rate: 0.5, count: 3, on: true, name: "x".into(), strides: None, on_later: None }
    }

    fn optional() -> [OptionalLeaf; 2] {
        [OptionalLeaf::new("strides", LeafKind::Integer), OptionalLeaf::new("on_later", LeafKind::Boolean)]
    }

    fn error(path: &str, value: toml::Value) -> PathError {
        set(&settings(), path, value, &optional()).unwrap_err()
    }

    #[test]
    fn every_error_reads_as_the_tail_of_a_message() {
        let e = || toml::from_str::<Settings>("rate = 1").unwrap_err();
        let cases = [
            (PathError::Unknown, "unknown setting".to_string()),
            (PathError::NotInteger, "must be an integer".into()),
            (PathError::IntegerTooLarge, "must be an integer of magnitude below 9e15 (no setting needs more)".into()),
            (PathError::NotBoolean, "must be true or false".into()),
            (PathError::NotNumber, "must be a number".into()),
            (PathError::NotNumberOrBooleanSetting, "not a number or boolean setting".into()),
            (PathError::DoesNotFit(e()), format!("does not fit the setting ({})", e().message())),
            (PathError::NotAValue("fast".into()), "`fast` is not a number or boolean".into()),
        ];
        for (error, message) in cases {
            assert_eq!(error.to_string(), message);
        }
    }

    #[test]
    fn each_cause_has_its_error() {
        assert_eq!(error("speed", toml::Value::Float(1.0)), PathError::Unknown);
        assert_eq!(error("rate.x", toml::Value::Float(1.0)), PathError::Unknown);
        assert_eq!(error("count", toml::Value::Float(1.5)), PathError::NotInteger);
        assert_eq!(error("strides", toml::Value::Float(1.5)), PathError::NotInteger);
        assert_eq!(error("count", toml::Value::Float(1e300)), PathError::IntegerTooLarge);
        assert_eq!(error("count", toml::Value::Float(f64::INFINITY)), PathError::NotInteger);
        assert_eq!(error("on", toml::Value::Integer(1)), PathError::NotBoolean);
        assert_eq!(error("rate", toml::Value::Boolean(true)), PathError::NotNumber);
        assert_eq!(error("name", toml::Value::Float(1.0)), PathError::NotNumberOrBooleanSetting);
        let e = error("count", toml::Value::Integer(-1));
        assert!(matches!(e, PathError::DoesNotFit(_)), "{e:?}");
        assert_eq!(e.to_string(), "does not fit the setting (invalid value: integer `-1`, expected u32)");
        assert_eq!(error("rate", toml::Value::String("fast".into())), PathError::NotAValue("fast".into()));
        assert_eq!(error("on", toml::Value::String("yes".into())), PathError::NotAValue("yes".into()));
        assert_eq!(parse_value(" fast "), Ok(toml::Value::String("fast".into())));
        assert_eq!(parse_value("\"rls\""), Ok(toml::Value::String("rls".into())));
        assert_eq!(parse_value("[1,"), Err(PathError::NotAValue("[1,".into())));
        assert_eq!(parse_value("a b"), Err(PathError::NotAValue("a b".into())));
    }

    #[test]
    fn values_convert_to_the_type_of_the_setting() {
        let s = set(&settings(), "count", toml::Value::Float(4.0), &[]).unwrap();
        assert_eq!(s.count, 4);
        let s = set(&s, "rate", toml::Value::Integer(2), &[]).unwrap();
        assert_eq!(s.rate, 2.0);
        let s = set(&s, "strides", toml::Value::Float(30.0), &optional()).unwrap();
        assert_eq!(s.strides, Some(30));
        // An absent optional leaf takes the kind it is declared with.
        let s = set(&s, "on_later", toml::Value::Boolean(true), &optional()).unwrap();
        assert_eq!(s.on_later, Some(true));
        assert_eq!(error("on_later", toml::Value::Integer(1)), PathError::NotBoolean);
        assert_eq!(get(&s, "rate"), Some(toml::Value::Float(2.0)));
        assert_eq!(get(&s, "name"), None);
        assert_eq!(parse_value("1e-3"), Ok(toml::Value::Float(1e-3)));
        let mut all = Vec::new();
        leaves(&toml::Value::try_from(&s).unwrap(), "", &mut all);
        assert_eq!(all, ["rate", "count", "on", "strides", "on_later"]);
    }
}
