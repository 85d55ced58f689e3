//! Test clouds shared by the integration tests.
#![allow(dead_code)]

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A torso-like patch in camera scan order: `rows x cols` samples of a half cylinder
/// (radius 0.16 m, 0.5 m long, centred 0.9 m in front of the robot base) with 0.5 mm depth
/// noise and skin-toned colours that vary smoothly.
pub fn torso_cloud(rows: usize, cols: usize, seed: u64) -> (Vec<[f32; 3]>, Vec<[u8; 3]>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut points = Vec::with_capacity(rows * cols);
    let mut colours = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        let x = -0.25 + 0.5 * r as f64 / (rows.max(2) - 1) as f64;
        for c in 0..cols {
            let theta = std::f64::consts::PI * (0.1 + 0.8 * c as f64 / (cols.max(2) - 1) as f64);
            let radius = 0.16 + 0.01 * (3.0 * x).sin() + rng.random_range(-0.0005..0.0005);
            let y = radius * theta.cos();
            let z = 0.25 + radius * theta.sin();
            points.push([(0.9 + x) as f32, y as f32, z as f32]);
            let shade = (200.0 + 30.0 * theta.sin() + rng.random_range(-5.0..5.0)) as u8;
            colours.push([
                shade,
                (shade as f32 * 0.75) as u8,
                (shade as f32 * 0.6) as u8,
            ]);
        }
    }
    (points, colours)
}

/// Per-point distance bound for a quantisation step: half a step per axis, plus f32
/// rounding of coordinates around 1 m.
pub fn point_bound_m(step_m: f64) -> f64 {
    step_m * 0.5 * 3f64.sqrt() + 1e-6
}

/// Per-axis bound for a quantisation step.
pub fn axis_bound_m(step_m: f64) -> f64 {
    step_m * 0.5 + 1e-6
}
