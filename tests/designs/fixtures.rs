//! Reading the fixtures written from the pinned SALib (tests/fixtures/).

#![allow(dead_code)]

use serde_json::Value;

/// The fixture `name` of tests/fixtures/.
pub fn fixture(name: &str) -> Value {
    let path = format!("{}/tests/fixtures/salib/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A list of floats (null: NaN).
pub fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("a list").iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()
}

/// A list of integers.
pub fn ints(v: &Value) -> Vec<i64> {
    v.as_array().expect("a list").iter().map(|x| x.as_i64().expect("an integer")).collect()
}

/// A list of u64 written as strings.
pub fn u64s(v: &Value) -> Vec<u64> {
    v.as_array().expect("a list").iter().map(|x| x.as_str().expect("a string").parse().expect("a u64")).collect()
}

pub fn usize_of(v: &Value) -> usize {
    v.as_u64().expect("a count") as usize
}

/// `|a - b| <= tol * max(1, |b|)`: absolute below 1, relative above.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0) || (a.is_nan() && b.is_nan())
}

/// The largest `|a - b| / max(1, |b|)` over the pairs.
pub fn worst(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)).fold(0.0, f64::max)
}

/// `splitmix64(i) | 1`: the odd weights of the fixtures' digests.
pub fn weight(i: u64) -> u64 {
    let mut z = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) | 1
}
