//! Helpers shared by the model tests: a seeded generator and random
//! points of the error state around turn90's turn.
#![allow(dead_code)]

pub mod solve;

use rdv_core::model::{Model, NU, NX};
use rdv_core::scenario::Scenario;

/// A small deterministic generator (xorshift64*), so failures reproduce.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * r
    }
}

pub fn random_point(rng: &mut Rng) -> ([f64; NX], [f64; NU]) {
    let x = [
        rng.uniform(-50.0, 50.0),
        rng.uniform(-50.0, 50.0),
        rng.uniform(-60.0, -1.0),
        rng.uniform(-3.0, 3.0),
        rng.uniform(-0.1, 0.15),
        rng.uniform(-0.5, 0.5),
        rng.uniform(-0.4, 0.4),
        rng.uniform(10.0, 18.0),
        // around the turn of turn90, where the curvature blends and bends
        rng.uniform(1190.0, 1270.0),
    ];
    let u = [
        rng.uniform(0.0, 2.0),
        rng.uniform(-0.08, 0.08),
        rng.uniform(0.2, 0.7),
        rng.uniform(-2.0, 2.0),
    ];
    (x, u)
}

/// turn90's model (the curvature blends around s_G = 1200 m).
pub fn turn_model() -> Model {
    Scenario::turn90().model()
}
