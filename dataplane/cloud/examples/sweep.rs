//! Prints a settings sweep for a synthetic 30k-point torso patch in scan order:
//! `cargo run --example sweep [-- ROWS COLS REPEATS]`.

use std::io::Write;

use teleecho_cloud::{cube_extent_m, quantisation_bits_for, sweep};

/// A half cylinder (radius 0.16 m, 0.5 m long) sampled in scan order, with a deterministic
/// ±0.5 mm ripple standing in for depth noise.
fn torso(rows: usize, cols: usize) -> (Vec<[f32; 3]>, Vec<[u8; 3]>) {
    let mut points = Vec::with_capacity(rows * cols);
    let mut colours = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        let x = -0.25 + 0.5 * r as f64 / (rows.max(2) - 1) as f64;
        for c in 0..cols {
            let theta = std::f64::consts::PI * (0.1 + 0.8 * c as f64 / (cols.max(2) - 1) as f64);
            let noise = 0.0005 * ((r * 7919 + c * 104_729) as f64).sin();
            let radius = 0.16 + 0.01 * (3.0 * x).sin() + noise;
            points.push([
                (0.9 + x) as f32,
                (radius * theta.cos()) as f32,
                (0.25 + radius * theta.sin()) as f32,
            ]);
            let shade = (200.0 + 30.0 * theta.sin()) as u8;
            colours.push([
                shade,
                (f32::from(shade) * 0.75) as u8,
                (f32::from(shade) * 0.6) as u8,
            ]);
        }
    }
    (points, colours)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let (rows, cols, repeats) = match args[..] {
        [r, c, n] => (r, c, n),
        _ => (150, 200, 7),
    };
    let (points, colours) = torso(rows, cols);
    let bits = quantisation_bits_for(cube_extent_m(&points), 0.001)?;
    let settings: Vec<(u32, u8, u8)> = [0u8, 5, 7, 10].iter().map(|&s| (bits, s, s)).collect();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{} points, extent {:.3} m, 1 mm -> {bits} bits, colour on",
        points.len(),
        cube_extent_m(&points)
    )?;
    writeln!(
        out,
        "bits speed  bytes   bits/pt  enc_ms  dec_ms  rms_mm  max_mm  ordered"
    )?;
    for no_colour in [false, true] {
        let c = if no_colour { None } else { Some(&colours[..]) };
        if no_colour {
            writeln!(out, "-- positions only")?;
        }
        for row in sweep(&points, c, &settings, repeats)? {
            writeln!(
                out,
                "{:>4} {:>2}/{:<2} {:>7} {:>8.2} {:>7.2} {:>7.2} {:>7.3} {:>7.3}  {}",
                row.bits,
                row.encode_speed,
                row.decode_speed,
                row.bytes,
                row.bits_per_point,
                row.encode_ms_median,
                row.decode_ms_median,
                row.rms_error_m * 1e3,
                row.max_error_m * 1e3,
                row.order_preserved
            )?;
        }
    }
    Ok(())
}
