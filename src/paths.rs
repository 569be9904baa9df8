//! Dotted paths into any serde-serializable settings (`learner.learning_rate`,
//! `protocol.phases.2.belt1`): list, read and set numeric or boolean leaves
//! through their TOML form.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Why a path could not be set.
#[derive(Debug, Clone, PartialEq)]
pub enum PathError {
    Unknown,
    Type(String),
}

/// Parses a command-line value as a TOML value (`1e-3`, `30`, `true`).
pub fn parse_value(text: &str) -> Result<toml::Value, String> {
    #[derive(serde::Deserialize)]
    struct V {
        v: toml::Value,
    }
    let t = text.trim();
    toml::from_str::<V>(&format!("v = {t}")).map(|v| v.v).map_err(|_| format!("`{t}` is not a number or boolean"))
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

fn slot<'a>(root: &'a mut toml::Value, path: &str, optional: bool) -> Option<&'a mut toml::Value> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = root;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        cur = match cur {
            toml::Value::Table(t) => {
                if last && optional && !t.contains_key(*part) {
                    t.insert(part.to_string(), toml::Value::Float(f64::NAN));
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
    let s = slot(&mut v, path, false)?;
    match s {
        toml::Value::Integer(_) | toml::Value::Float(_) | toml::Value::Boolean(_) => Some(s.clone()),
        _ => None,
    }
}

/// A copy of `settings` with the leaf at `path` set to `value`, converted to
/// the leaf's type (an integral float for an integer, an integer for a
/// float). `optional` lists paths that may be absent (unset options).
pub fn set<T: Serialize + DeserializeOwned>(
    settings: &T,
    path: &str,
    value: toml::Value,
    optional: &[&str],
) -> Result<T, PathError> {
    set_many(settings, &[(path.to_string(), value)], optional).map_err(|(_, e)| e)
}

/// [`set`] for several paths with one conversion; the error names the path.
pub fn set_many<T: Serialize + DeserializeOwned>(
    settings: &T,
    assignments: &[(String, toml::Value)],
    optional: &[&str],
) -> Result<T, (String, PathError)> {
    let mut root = toml::Value::try_from(settings).expect("settings serialize");
    for (path, value) in assignments {
        assign(&mut root, path, value.clone(), optional).map_err(|e| (path.clone(), e))?;
    }
    let last = assignments.last().map_or(String::new(), |(p, _)| p.clone());
    root.try_into().map_err(|e: toml::de::Error| (last, PathError::Type(e.message().to_string())))
}

fn assign(root: &mut toml::Value, path: &str, value: toml::Value, optional: &[&str]) -> Result<(), PathError> {
    let is_optional = optional.contains(&path);
    let leaf = slot(root, path, is_optional).ok_or(PathError::Unknown)?;
    let converted = match (&*leaf, &value) {
        (toml::Value::Float(_), toml::Value::Float(_)) => value,
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
        (toml::Value::Integer(_), toml::Value::Integer(_)) => value,
        (toml::Value::Integer(_), toml::Value::Float(f)) => {
            if f.fract() == 0.0 && f.abs() < 9.0e15 {
                toml::Value::Integer(*f as i64)
            } else {
                return Err(PathError::Type("must be an integer".into()));
            }
        }
        (toml::Value::Boolean(_), toml::Value::Boolean(_)) => value,
        (toml::Value::Boolean(_), _) => return Err(PathError::Type("must be true or false".into())),
        (toml::Value::Integer(_) | toml::Value::Float(_), _) => return Err(PathError::Type("must be a number".into())),
        _ => return Err(PathError::Type("not a number or boolean setting".into())),
    };
    // An unset option keeps the type of what is given.
    let converted = match (is_optional, &converted) {
        (true, toml::Value::Float(f)) if path.ends_with("strides") || path.ends_with("fast_belt") => {
            if f.fract() == 0.0 {
                toml::Value::Integer(*f as i64)
            } else {
                return Err(PathError::Type("must be an integer".into()));
            }
        }
        _ => converted,
    };
    *leaf = converted;
    Ok(())
}
