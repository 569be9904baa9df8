//! The platform fingerprint: what computed a result, so that
//! results from platforms whose math differs never mix unnoticed.
//!
//! A [`Platform`] is the target triple the binary was built for, the C
//! library it runs on where that can be told, which math the job path uses
//! ([`crate::math::MODE`]) and the fingerprint: SHA-256 over the exact bits
//! of a fixed battery of the calls the job path makes ([`battery`]): a few
//! hundred arguments each of `sin`, `cos`, `asin`, `atan`, `hypot`, `powf`,
//! `exp`, `ln`, `ln_1p` and `log10` over the ranges the model uses,
//! Carlson's `R_F` at the stance's arguments, the Gauss–Legendre nodes and
//! weights, and the first standard-normal draws of every ChaCha20 stream
//! the noise channels draw from ([`NOISE_STREAMS`], docs/model.md §6).
//!
//! With the default portable math every one of these is computed by code
//! compiled into gaitsweep (IEEE arithmetic and the `libm` crate), so the
//! fingerprint is the same on every platform, and proves it there; with the
//! feature `platform-math` it changes with the C library. Two platforms with
//! one fingerprint compute the same bits for the battery, and (the battery
//! being the job path's every transcendental call, over its ranges) for a
//! job; a test pins one job's summary bits besides (`tests/platform.rs`).

use std::fmt;
use std::sync::OnceLock;

use rand_chacha::ChaCha20Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::math;

/// Key of a part's or a trace's platform (JSON) in its Parquet metadata.
pub const METADATA_KEY: &str = "gaitsweep.platform";

/// What computed a result (see the module documentation).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Platform {
    /// The target triple, e.g. `x86_64-unknown-linux-gnu`.
    pub target: String,
    /// The C library and its version where known, e.g. `glibc 2.36`, else
    /// the family (`musl`, `macOS libSystem`, ...) or `unknown`.
    pub libc: String,
    /// `portable` or `platform` ([`crate::math::MODE`]).
    pub math: String,
    /// SHA-256 (hex) of the battery's bits.
    pub fingerprint: String,
}

impl Platform {
    /// The platform this process runs on (computed once).
    pub fn current() -> &'static Platform {
        static CURRENT: OnceLock<Platform> = OnceLock::new();
        CURRENT.get_or_init(|| Platform {
            target: env!("GAITSWEEP_TARGET").to_string(),
            libc: c_library(),
            math: math::MODE.to_string(),
            fingerprint: fingerprint(),
        })
    }

    /// The first 16 hex digits of the fingerprint, as messages show it.
    pub fn short(&self) -> &str {
        self.fingerprint.get(..16).unwrap_or(&self.fingerprint)
    }

    /// As JSON, the value of [`METADATA_KEY`].
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("platform serializes")
    }

    /// The key-value metadata of a table this platform computed.
    pub fn metadata(&self) -> (String, String) {
        (METADATA_KEY.to_string(), self.to_json())
    }
}

impl fmt::Display for Platform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}, {}, {} math, fingerprint {}", self.target, self.libc, self.math, self.short())
    }
}

/// The C library, as far as it can be told without unsafe code: glibc's
/// version from `getconf GNU_LIBC_VERSION` (the C library of the system,
/// which a dynamically linked binary uses), else the target's family.
fn c_library() -> String {
    if cfg!(all(target_os = "linux", target_env = "gnu")) {
        let out = std::process::Command::new("getconf").arg("GNU_LIBC_VERSION").output();
        return match out {
            Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
            _ => "glibc (version unknown)".to_string(),
        };
    }
    let family = if cfg!(target_env = "musl") {
        "musl"
    } else if cfg!(target_vendor = "apple") {
        "Apple libSystem"
    } else if cfg!(target_env = "msvc") {
        "Microsoft C runtime"
    } else if cfg!(all(windows, target_env = "gnu")) {
        "MinGW C runtime"
    } else {
        "unknown"
    };
    family.to_string()
}

/// `n` evenly spaced points from `a` to `b` (both included).
fn span(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |k| a + (b - a) * (k as f64 / (n - 1) as f64))
}

/// `n` points from `a` to `b` spaced evenly in the logarithm, by
/// repeated multiplication (arithmetic only).
fn geometric(a: f64, b: f64, n: usize) -> Vec<f64> {
    let ratio = math::powf(b / a, 1.0 / (n - 1) as f64);
    std::iter::successors(Some(a), |x| Some(x * ratio)).take(n).collect()
}

/// How many arguments each call of the battery gets.
const ARGUMENTS: usize = 300;
/// Draws taken from each noise channel for the battery.
const DRAWS: usize = 256;

/// The ChaCha20 stream ids of the noise channels, in their order
/// (docs/model.md §6): the battery draws from each. The engine knows no
/// channel; a test of this module checks that these are the channels'
/// (`noise::Channel`), stream for stream.
pub const NOISE_STREAMS: [u64; 7] = [1, 2, 3, 4, 5, 6, 7];

/// The battery: each call of the job path, by name, with the bits of its
/// results at fixed arguments (see the module documentation).
pub fn battery() -> Vec<(&'static str, Vec<u64>)> {
    let bits = |it: &mut dyn Iterator<Item = f64>| it.map(f64::to_bits).collect::<Vec<u64>>();
    let n = ARGUMENTS;
    // Stance and step angles (about ±1), the pulse phase's 2 pi range, and
    // large arguments for the argument reduction.
    let angles: Vec<f64> = span(-1.6, 1.6, n).chain(span(-7.0, 7.0, n)).chain(geometric(1e-9, 1e5, n)).collect();
    let positive = geometric(1e-12, 1e4, n);
    let rf_arguments = span(-1.5, 1.5, n).flat_map(|u| {
        let (s, c) = math::sin_cos(u);
        [(0.3 * c * c, 0.3 + 0.1 * u * u, 0.3), (1.2 * s * s, 0.1 + 0.5 * u * u, 1.2)]
    });
    vec![
        ("sin", bits(&mut angles.iter().map(|&x| math::sin(x)))),
        ("cos", bits(&mut angles.iter().map(|&x| math::cos(x)))),
        ("sin_cos", bits(&mut angles.iter().flat_map(|&x| <[f64; 2]>::from(math::sin_cos(x))))),
        ("asin", bits(&mut span(-1.0, 1.0, n).map(math::asin))),
        ("atan", bits(&mut span(-3.0, 3.0, n).chain(geometric(1e-8, 1e8, n)).map(math::atan))),
        ("hypot", bits(&mut span(-3.0, 3.0, n).flat_map(|x| [math::hypot(x, 1.0), math::hypot(x * 1e-3, 1e-4)]))),
        ("powf", bits(&mut powf_arguments(n).map(|(x, y)| math::powf(x, y)))),
        ("exp", bits(&mut span(-40.0, 10.0, n).chain(span(0.0, 4.0, n).map(|x| -x * x / 2.0)).map(math::exp))),
        ("ln", bits(&mut positive.iter().chain(&geometric(1e-16, 1.0, n)).map(|&x| math::ln(x)))),
        ("ln_1p", bits(&mut span(-0.9, 3.0, n).map(math::ln_1p))),
        ("log10", bits(&mut positive.iter().map(|&x| math::log10(x)))),
        (
            "carlson_rf",
            bits(&mut rf_arguments.map(|(x, y, z)| crate::numerics::carlson_rf(x, y, z).unwrap_or(f64::NAN))),
        ),
        ("gauss_legendre", bits(&mut crate::numerics::gauss_legendre().iter().flat_map(|&(x, w)| [x, w]))),
        ("normal", bits(&mut normal_draws())),
    ]
}

/// The step-size control's `e^-0.2`, the memory weight's `((1 + c)/2)^p`
/// and the spec's `10^x`.
fn powf_arguments(n: usize) -> impl Iterator<Item = (f64, f64)> {
    let step = geometric(1e-10, 1e6, n).into_iter().map(|e| (e, -0.2));
    let memory = span(-1.0, 1.0, n).flat_map(|c| [1.0, 2.0, 4.5].map(|p| ((1.0 + c) / 2.0, p)));
    let decades = span(-8.0, 3.0, n).map(|x| (10.0, x));
    step.chain(memory).chain(decades)
}

/// The first draws of every channel for two seeds: seeded as a job's
/// channels are (the key from the seed, the channel's stream id).
fn normal_draws() -> impl Iterator<Item = f64> {
    [1u64, 2024].into_iter().flat_map(|seed| {
        NOISE_STREAMS.into_iter().flat_map(move |stream| {
            let mut rng = ChaCha20Rng::seed_from_u64(seed);
            rng.set_stream(stream);
            (0..DRAWS).map(move |_| math::normal::StandardNormal.sample(&mut rng))
        })
    })
}

/// SHA-256 (hex) over the math mode and the battery's bits.
pub fn fingerprint() -> String {
    hash(&battery())
}

fn hash(battery: &[(&str, Vec<u64>)]) -> String {
    let mut h = Sha256::new();
    h.update(format!("gaitsweep platform fingerprint v1\nmath={}\n", math::MODE).as_bytes());
    for (name, values) in battery {
        h.update(format!("{name} {}\n", values.len()).as_bytes());
        for v in values {
            h.update(v.to_le_bytes());
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_battery_is_deterministic_and_covers_every_call() {
        let (a, b) = (battery(), battery());
        assert_eq!(a, b);
        assert_eq!(fingerprint(), fingerprint());
        let names: Vec<&str> = a.iter().map(|(n, _)| *n).collect();
        assert_eq!(
            names,
            [
                "sin",
                "cos",
                "sin_cos",
                "asin",
                "atan",
                "hypot",
                "powf",
                "exp",
                "ln",
                "ln_1p",
                "log10",
                "carlson_rf",
                "gauss_legendre",
                "normal"
            ]
        );
        // A few hundred arguments each; every value a number (no NaN from a
        // call outside its domain).
        for (name, values) in &a {
            let least = if *name == "gauss_legendre" { 24 } else { ARGUMENTS };
            assert!(values.len() >= least, "{name}: {}", values.len());
            assert!(values.iter().all(|v| !f64::from_bits(*v).is_nan()), "{name}");
        }
        assert_eq!(a.last().unwrap().1.len(), 2 * 7 * DRAWS);
    }

    /// The portable math's fingerprint, as 0.2.0 computed it: the same on
    /// every platform (docs/guide/src/determinism.md), so a change to the battery or
    /// to the bits of any call on the job path shows here.
    #[test]
    #[cfg(not(feature = "platform-math"))]
    fn the_portable_fingerprint_is_pinned() {
        assert_eq!(fingerprint(), "66dfdd2104085cc6df46b6e113923a51ca7efa355fb497bce9db4b1a6ca1cf2d");
    }

    /// The battery draws what a job's noise channels draw: their streams,
    /// in their order, seeded as `noise::channel_rng` seeds them.
    #[test]
    fn the_battery_draws_from_every_noise_channel() {
        use crate::noise::{Channel, channel_rng};
        assert_eq!(NOISE_STREAMS, Channel::ALL.map(|c| c as u64));
        let channels: Vec<f64> = [1u64, 2024]
            .into_iter()
            .flat_map(|seed| {
                Channel::ALL.into_iter().flat_map(move |c| {
                    let mut rng = channel_rng(seed, c);
                    (0..DRAWS).map(move |_| math::normal::StandardNormal.sample(&mut rng))
                })
            })
            .collect();
        let battery: Vec<f64> = normal_draws().collect();
        assert_eq!(
            channels.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            battery.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn the_fingerprint_changes_with_any_bit_of_the_battery() {
        let f = fingerprint();
        assert_eq!(f.len(), 64);
        assert!(f.chars().all(|c| c.is_ascii_hexdigit()));
        // One last bit flipped anywhere changes it.
        let mut b = battery();
        for i in 0..b.len() {
            b[i].1[7] ^= 1;
            assert_ne!(hash(&b), f, "{}", b[i].0);
            b[i].1[7] ^= 1;
        }
        assert_eq!(hash(&b), f);
    }

    #[test]
    fn the_current_platform_names_target_c_library_math_and_fingerprint() {
        let p = Platform::current();
        assert_eq!(p.target, env!("GAITSWEEP_TARGET"));
        assert!(!p.target.is_empty() && !p.libc.is_empty());
        if cfg!(all(target_os = "linux", target_env = "gnu")) {
            assert!(p.libc.starts_with("glibc"), "{}", p.libc);
        }
        assert_eq!(p.math, math::MODE);
        assert_eq!(p.fingerprint, fingerprint());
        assert_eq!(p.to_string(), format!("{}, {}, {} math, fingerprint {}", p.target, p.libc, p.math, p.short()));
        let (key, value) = p.metadata();
        assert_eq!(key, "gaitsweep.platform");
        assert_eq!(serde_json::from_str::<Platform>(&value).unwrap(), *p);
    }
}
