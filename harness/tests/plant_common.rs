//! Helpers shared by the plant tests (included with `#[path]`; also built as
//! its own empty test target).
#![allow(dead_code)]

use std::path::PathBuf;

use rns_controller::Model;
use rns_harness::plant::{PlantKind, PlantOptions};

pub fn model_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models").join(format!("{name}.toml"))
}

pub fn load(name: &str) -> Model {
    Model::load(model_path(name)).expect("model loads")
}

pub fn options(kind: PlantKind, dt: f64, substeps: usize) -> PlantOptions {
    PlantOptions { kind, dt, substeps, ..PlantOptions::default() }
}

/// A small deterministic generator for test configurations (xorshift64*).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}
