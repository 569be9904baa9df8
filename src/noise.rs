//! Noise channels (docs/model.md §6) and where their standard-normal draws come
//! from: independent deterministic streams, or a replay of recorded draws.
//!
//! Every channel draws from its own ChaCha20 stream: the key is expanded
//! from the job seed (`SeedableRng::seed_from_u64`) and the channel is the
//! ChaCha stream id, so turning one channel up leaves every draw of every
//! other channel unchanged: common random numbers across sweep cells. A job
//! does not draw for a channel at level 0 ([`Streams::for_levels`]): its
//! draws would be multiplied away, and skipping them changes no other
//! channel's (15 of a stride's 26 draws at the default levels).

use rand_chacha::ChaCha20Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};

use crate::math::normal::StandardNormal;
use crate::model::{MidstanceState, SetPoints};
use crate::validate::{Checks, Invalid};

/// The noise levels of docs/model.md §6 (the exploration's is
/// `learner.exploration_std`): how each channel's standard-normal draws
/// enter a stride.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseLevels {
    /// Velocity feedback noise, per step.
    pub velocity: f64,
    /// Multiplicative noise on the measured cost.
    pub energy_multiplicative: f64,
    /// Additive noise on the measured cost.
    pub energy_additive: f64,
    /// Noise on the sensed belt speeds; unset = `energy_multiplicative`,
    /// as in the reference.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub context: Option<f64>,
    /// Sensory noise on the states the learner regresses on.
    pub state: f64,
    /// Unresolved motor noise: the body executes `p + eta`, the learner records `p`.
    pub motor_unresolved: f64,
}

impl Default for NoiseLevels {
    fn default() -> Self {
        NoiseLevels {
            velocity: 0.0,
            energy_multiplicative: 0.0001,
            energy_additive: 0.0,
            context: None,
            state: 0.0,
            motor_unresolved: 0.0,
        }
    }
}

impl NoiseLevels {
    /// The level of the context channel (docs/model.md §6).
    pub fn context_level(&self) -> f64 {
        self.context.unwrap_or(self.energy_multiplicative)
    }

    /// Checks every level; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.non_negative("velocity", self.velocity);
        c.non_negative("energy_multiplicative", self.energy_multiplicative);
        c.non_negative("energy_additive", self.energy_additive);
        if let Some(x) = self.context {
            c.non_negative("context", x);
        }
        c.non_negative("state", self.state);
        c.non_negative("motor_unresolved", self.motor_unresolved);
        c.result()
    }

    /// Unresolved motor noise: the set-points the body executes, `p + eta`
    /// (docs/model.md §6).
    pub fn executed(&self, p: &SetPoints, z: &StrideDraws) -> SetPoints {
        SetPoints::from_fn(|k| p[k] + self.motor_unresolved * z.motor[k])
    }

    /// The velocity feedback noise of each step, `sigma_velocity z`.
    pub fn velocity(&self, z: &StrideDraws) -> [f64; 2] {
        [self.velocity * z.velocity[0], self.velocity * z.velocity[1]]
    }

    /// The measured cost `J_hat = J (1 + sigma_em z) + sigma_ea z`
    /// (docs/model.md §5 item 7).
    pub fn measured_cost(&self, j: f64, z: &StrideDraws) -> f64 {
        j * (1.0 + self.energy_multiplicative * z.energy_multiplicative) + self.energy_additive * z.energy_additive
    }

    /// The sensed context: the belt speeds at the stride's end, each times
    /// `(1 + sigma_context z)` (docs/model.md §5 item 12).
    pub fn sensed_context(&self, speeds: [f64; 2], z: &StrideDraws) -> [f64; 2] {
        let c = self.context_level();
        [speeds[0] * (1.0 + c * z.context[0]), speeds[1] * (1.0 + c * z.context[1])]
    }

    /// The states the learner regresses on, `s[2..5]`, with sensory noise
    /// (docs/model.md §6); `z` are the state channel's four draws.
    pub fn sensed_state(&self, s: &MidstanceState, z: &[f64; 4]) -> [f64; 4] {
        let l = self.state;
        [s.theta_dot + l * z[0], s.y_foot + l * z[1], s.sum_y + l * z[2], s.v_swing + l * z[3]]
    }
}

/// The noise channels, with their ChaCha stream ids (docs/model.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u64)]
pub enum Channel {
    /// Item 1 of docs/model.md §5: 8 draws a stride.
    Exploration = 1,
    /// Controller velocity feedback: one draw a step.
    Velocity = 2,
    /// Item 7: the multiplicative cost noise, one a stride.
    EnergyMultiplicative = 3,
    /// Item 7: the additive cost noise, one a stride.
    EnergyAdditive = 4,
    /// Item 12: the sensed belt speeds, two a stride.
    Context = 5,
    /// Sensory noise on the states the learner regresses on: 4 a stride
    /// (plus 4 for the initial state).
    State = 6,
    /// Unresolved motor noise on the executed set-points: 8 a stride.
    Motor = 7,
}

impl Channel {
    pub const ALL: [Channel; 7] = [
        Channel::Exploration,
        Channel::Velocity,
        Channel::EnergyMultiplicative,
        Channel::EnergyAdditive,
        Channel::Context,
        Channel::State,
        Channel::Motor,
    ];
}

/// The standard-normal draws of one stride, by channel (multiply by the
/// channel's level to get the noise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StrideDraws {
    pub exploration: [f64; 8],
    pub velocity: [f64; 2],
    pub energy_multiplicative: f64,
    pub energy_additive: f64,
    pub context: [f64; 2],
    /// On the sensed state after the stride (components 2..5).
    pub state: [f64; 4],
    pub motor: [f64; 8],
}

/// Where a job's draws come from.
pub trait NoiseSource {
    /// Draws for the sensed initial state (the State channel, 4 numbers),
    /// taken once before the first stride.
    fn initial_state(&mut self) -> [f64; 4];
    /// Draws for the next stride.
    fn next_stride(&mut self) -> StrideDraws;
}

/// Independent ChaCha20 streams per channel, from one job seed.
#[derive(Debug, Clone)]
pub struct Streams {
    rngs: [ChaCha20Rng; 7],
    /// Which channels are drawn; the others give 0.
    drawn: [bool; 7],
}

impl Streams {
    /// Every channel drawn.
    pub fn new(seed: u64) -> Self {
        Streams { rngs: Channel::ALL.map(|c| channel_rng(seed, c)), drawn: [true; 7] }
    }

    /// The channels `levels` turns on drawn, and 0 for those at level 0
    /// (whose draws a stride would multiply by 0); the exploration is
    /// always drawn. Each drawn channel's draws are those of
    /// [`Streams::new`].
    pub fn for_levels(seed: u64, levels: &NoiseLevels) -> Self {
        let on = |c: Channel| match c {
            Channel::Exploration => true,
            Channel::Velocity => levels.velocity != 0.0,
            Channel::EnergyMultiplicative => levels.energy_multiplicative != 0.0,
            Channel::EnergyAdditive => levels.energy_additive != 0.0,
            Channel::Context => levels.context_level() != 0.0,
            Channel::State => levels.state != 0.0,
            Channel::Motor => levels.motor_unresolved != 0.0,
        };
        Streams { drawn: Channel::ALL.map(on), ..Streams::new(seed) }
    }

    fn fill<const N: usize>(&mut self, c: Channel) -> [f64; N] {
        if !self.drawn[c as usize - 1] {
            return [0.0; N];
        }
        let rng = &mut self.rngs[c as usize - 1];
        std::array::from_fn(|_| StandardNormal.sample(rng))
    }
}

/// The stream of one channel for a job seed.
pub fn channel_rng(seed: u64, channel: Channel) -> ChaCha20Rng {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    rng.set_stream(channel as u64);
    rng
}

impl NoiseSource for Streams {
    fn initial_state(&mut self) -> [f64; 4] {
        self.fill(Channel::State)
    }

    fn next_stride(&mut self) -> StrideDraws {
        StrideDraws {
            exploration: self.fill(Channel::Exploration),
            velocity: self.fill(Channel::Velocity),
            energy_multiplicative: self.fill::<1>(Channel::EnergyMultiplicative)[0],
            energy_additive: self.fill::<1>(Channel::EnergyAdditive)[0],
            context: self.fill(Channel::Context),
            state: self.fill(Channel::State),
            motor: self.fill(Channel::Motor),
        }
    }
}

/// Recorded draws fed back to the same channels, stride by stride (the
/// golden CSVs' `noise_*` columns). Past the end of the recording every
/// draw is 0; channels that were not recorded are 0.
#[derive(Debug, Clone, Default)]
pub struct Replay {
    strides: Vec<StrideDraws>,
    initial_state: [f64; 4],
    next: usize,
}

impl Replay {
    pub fn new(strides: Vec<StrideDraws>) -> Self {
        Replay { strides, initial_state: [0.0; 4], next: 0 }
    }

    /// Number of recorded strides.
    pub fn len(&self) -> usize {
        self.strides.len()
    }

    pub fn is_empty(&self) -> bool {
        self.strides.is_empty()
    }
}

impl NoiseSource for Replay {
    fn initial_state(&mut self) -> [f64; 4] {
        self.initial_state
    }

    fn next_stride(&mut self) -> StrideDraws {
        let d = self.strides.get(self.next).copied().unwrap_or_default();
        self.next += 1;
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_deterministic() {
        let mut a = Streams::new(42);
        let mut b = Streams::new(42);
        for _ in 0..10 {
            assert_eq!(a.next_stride(), b.next_stride());
        }
        let mut c = Streams::new(43);
        assert_ne!(Streams::new(42).next_stride(), c.next_stride());
    }

    #[test]
    fn channels_are_independent_streams() {
        // Each channel's sequence is that of its own stream, whatever the
        // other channels consume.
        let mut s = Streams::new(7);
        let mut explore = channel_rng(7, Channel::Exploration);
        let mut motor = channel_rng(7, Channel::Motor);
        let _ = s.initial_state();
        for _ in 0..5 {
            let d = s.next_stride();
            let e: [f64; 8] = std::array::from_fn(|_| StandardNormal.sample(&mut explore));
            let m: [f64; 8] = std::array::from_fn(|_| StandardNormal.sample(&mut motor));
            assert_eq!(d.exploration, e);
            assert_eq!(d.motor, m);
        }
        // And the channels differ from one another.
        let d = Streams::new(7).next_stride();
        assert_ne!(d.exploration, d.motor);
        assert_ne!(d.velocity[0], d.context[0]);
    }

    #[test]
    fn a_channel_at_level_zero_is_not_drawn_and_the_others_are_unchanged() {
        let levels = NoiseLevels { state: 1e-4, ..Default::default() };
        let (mut all, mut some) = (Streams::new(5), Streams::for_levels(5, &levels));
        assert_eq!(all.initial_state(), some.initial_state());
        for _ in 0..20 {
            let (a, s) = (all.next_stride(), some.next_stride());
            // On at the default levels (context follows the multiplicative cost noise), and state.
            assert_eq!(
                (a.exploration, a.energy_multiplicative, a.context, a.state),
                (s.exploration, s.energy_multiplicative, s.context, s.state)
            );
            // Off: velocity, additive cost noise, motor.
            assert_eq!((s.velocity, s.energy_additive, s.motor), ([0.0; 2], 0.0, [0.0; 8]));
            assert_ne!(a.motor, [0.0; 8]);
        }
        let quiet = NoiseLevels { energy_multiplicative: 0.0, ..Default::default() };
        let d = Streams::for_levels(5, &quiet).next_stride();
        assert_eq!((d.energy_multiplicative, d.context), (0.0, [0.0; 2]));
        assert_eq!(d.exploration, Streams::new(5).next_stride().exploration);
    }

    #[test]
    fn draws_look_standard_normal() {
        let mut s = Streams::new(1);
        let xs: Vec<f64> = (0..5000).flat_map(|_| s.next_stride().exploration).collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.03, "{var}");
    }

    #[test]
    fn replay_feeds_recorded_draws_then_zeros() {
        let d = StrideDraws { energy_additive: 1.5, ..Default::default() };
        let mut r = Replay::new(vec![d]);
        assert_eq!(r.next_stride(), d);
        assert_eq!(r.next_stride(), StrideDraws::default());
    }
}
