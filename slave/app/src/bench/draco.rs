//! `bench draco`: Draco settings (quantisation bits, speeds, point order, with and without
//! colour) on real frames of the default scene, rendered in virtual time.

use std::io::Write;

use anyhow::bail;
use teleecho_geometry::stats::quantile;
use teleecho_slave_agent::CloudSettings;
use teleecho_slave_core::perception::VoxelOrder;
use teleecho_slave_sim::WorldOptions;
use teleecho_slave_sim::drivers::SimCameraOptions;

use crate::sim_rig::virtual_perception;

/// `bench draco`: Draco settings on `frames` real frames of the default scene.
pub fn draco(frames: usize, options: &CloudSettings, out: &mut impl Write) -> anyhow::Result<()> {
    if !(1..=100).contains(&frames) {
        bail!("--frames must be in [1, 100]");
    }
    let mut clouds = Vec::new();
    let mut first_seen = Vec::new();
    for (order, into) in [
        (VoxelOrder::Serpentine, &mut clouds),
        (VoxelOrder::FirstSeen, &mut first_seen),
    ] {
        let options = CloudSettings {
            order,
            ..options.clone()
        };
        // Same seed, same virtual times: the same frames in both orders.
        let mut perception = virtual_perception(
            &WorldOptions::default(),
            &options,
            &SimCameraOptions::default(),
        )?;
        perception.register()?;
        for _ in 0..frames {
            perception.next_frame()?;
            perception.mark_published();
            into.push(perception.last_cloud().clone());
        }
    }
    let points: f64 = clouds.iter().map(|c| c.len() as f64).sum::<f64>() / clouds.len() as f64;
    writeln!(
        out,
        "draco settings on {frames} frame(s) of the default scene: {points:.0} points per frame \
         (voxel {:.1} mm), medians over frames",
        options.voxel_m * 1e3
    )?;
    writeln!(
        out,
        "{:>10} {:>4} {:>5} {:>6} {:>9} {:>9} {:>10} {:>10} {:>8} {:>8} {:>6}",
        "order",
        "bits",
        "speed",
        "colour",
        "bytes",
        "bits/pt",
        "encode ms",
        "decode ms",
        "rms mm",
        "max mm",
        "Mbit/s"
    )?;
    let speeds: [(u8, u8); 4] = [(0, 0), (5, 5), (7, 7), (10, 10)];
    let orders = [("serpentine", &clouds), ("first-seen", &first_seen)];
    for colour in [false, true] {
        for bits in 9..=12u32 {
            for (encode_speed, decode_speed) in speeds {
                for (order_name, clouds) in orders {
                    if order_name == "first-seen" && encode_speed != 10 {
                        continue; // the kd-tree coder reorders anyway
                    }
                    let mut rows = Vec::new();
                    for cloud in clouds.iter() {
                        let colours = colour.then_some(cloud.colours.as_slice());
                        let row = teleecho_cloud::sweep(
                            &cloud.points_m,
                            colours,
                            &[(bits, encode_speed, decode_speed)],
                            3,
                        )?;
                        rows.extend(row);
                    }
                    let med = |f: &dyn Fn(&teleecho_cloud::SweepRow) -> f64| {
                        let v: Vec<f64> = rows.iter().map(f).collect();
                        quantile(&v, 0.5).unwrap_or(f64::NAN)
                    };
                    let bytes = med(&|r| r.bytes as f64);
                    writeln!(
                        out,
                        "{order_name:>10} {bits:>4} {encode_speed:>5} {:>6} {bytes:>9.0} {:>9.2} {:>10.2} {:>10.2} {:>8.3} {:>8.3} {:>6.2}",
                        if colour { "yes" } else { "no" },
                        med(&|r| r.bits_per_point),
                        med(&|r| r.encode_ms_median),
                        med(&|r| r.decode_ms_median),
                        med(&|r| r.rms_error_m * 1e3),
                        med(&|r| r.max_error_m * 1e3),
                        bytes * 8.0 * 30.0 / 1e6
                    )?;
                }
            }
        }
    }
    Ok(())
}
