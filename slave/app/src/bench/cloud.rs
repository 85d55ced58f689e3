//! `bench cloud`: the whole point-cloud path in one process, in real time: the two
//! simulated Kinects render at 30 Hz, the pipeline deprojects, merges, crops, downsamples
//! and Draco-encodes, a zenoh session puts each frame on TCP loopback, and a second session
//! (another thread) receives and decodes it. Reports sustained rate, frames the cameras
//! produced that were never published, capture-to-decoded latency, sizes and per-stage
//! times (docs/benchmarks.md, "Point-cloud stream").

use std::io::Write;
use std::sync::mpsc::sync_channel;
use std::time::Duration;

use anyhow::{Context, bail};
use teleecho_cloud::FrameMeta;
use teleecho_dataplane::{DataPlaneKeys, DataPlaneOptions};
use teleecho_link::clock;
use teleecho_slave_agent::CloudSettings;
use teleecho_slave_agent::cloud_stream::ZenohCloudSink;
use teleecho_slave_agent::perception::{CloudSink, StageTimes};
use teleecho_slave_sim::WorldOptions;
use teleecho_slave_sim::drivers::{SimAmbulance, SimCameraOptions};
use zenoh::Wait;

use super::{open_listening_wait, quantile_ms, zenoh_error};

/// How long the bench waits for the subscriber to match the publisher.
const READY_TIMEOUT: Duration = Duration::from_secs(10);

/// What the receiving thread measured for one frame.
struct Received {
    sequence: u64,
    latency_s: f64,
    decode_s: f64,
    points: usize,
}

/// `bench cloud`: the whole stream for `seconds`, with `options`, around the patient of
/// `world`.
pub fn cloud(
    seconds: f64,
    options: &CloudSettings,
    world: &WorldOptions,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    if !(seconds.is_finite() && (1.0..=3600.0).contains(&seconds)) {
        bail!("--seconds must be in [1, 3600]");
    }
    let epoch = clock::now();
    let ambulance =
        SimAmbulance::build(world, Some(&SimCameraOptions::default()), clock::now, epoch)?;
    let world = ambulance
        .camera_world
        .context("the simulated ambulance has no cameras")?;
    let hardware = ambulance.hardware;
    let rig = hardware
        .cameras
        .context("the simulated ambulance has no cameras")?;
    let mut perception = options.perception(rig, &hardware.model.bed_from_robot_base, epoch)?;
    perception
        .register()
        .context("co-registering the simulated cameras")?;

    // Both sessions listen (so both are full peers with gossip on), each on a port the OS
    // picks; the console connects to the ambulance.
    let (publisher_session, endpoint) =
        open_listening_wait(DataPlaneOptions::new("bench", "bench-ambulance"))?;
    let mut subscriber_options = DataPlaneOptions::new("bench", "bench-console");
    subscriber_options.connect.push(endpoint);
    let (subscriber_session, _) = open_listening_wait(subscriber_options)?;
    let keys = DataPlaneKeys::new("bench", "bench-ambulance")?;
    let mut sink = ZenohCloudSink::declare(&publisher_session, keys.cloud.clone())?;
    let subscriber = subscriber_session
        .declare_subscriber(keys.cloud.clone())
        .with(zenoh::handlers::FifoChannel::new(256))
        .wait()
        .map_err(zenoh_error("declare subscriber"))?;

    // The receiver: decodes every frame as a console would, in its own thread.
    let (results_tx, results) = sync_channel::<Received>(4096);
    let receiver = std::thread::Builder::new()
        .name("bench-receiver".into())
        .spawn(move || {
            while let Ok(sample) = subscriber.recv() {
                let Some(meta) = sample
                    .attachment()
                    .and_then(|a| FrameMeta::from_json_bytes(&a.to_bytes()).ok())
                else {
                    continue;
                };
                let t = clock::now();
                let Ok(decoded) = teleecho_cloud::decode(&sample.payload().to_bytes()) else {
                    continue;
                };
                let decode_s = (clock::now() - t).as_secs_f64();
                let latency_s =
                    clock::unix_now_ns().saturating_sub(meta.capture_time_unix_ns) as f64 * 1e-9;
                let _ = results_tx.try_send(Received {
                    sequence: meta.sequence,
                    latency_s,
                    decode_s,
                    points: decoded.points_m.len(),
                });
            }
        })?;

    // Wait until the subscriber is matched, so the first frames are not lost to discovery.
    let ready_by = clock::now() + READY_TIMEOUT;
    let probe = publisher_session
        .declare_publisher(keys.cloud.clone())
        .wait()
        .map_err(zenoh_error("declare probe publisher"))?;
    while !probe
        .matching_status()
        .wait()
        .map_err(zenoh_error("matching status"))?
        .matching()
    {
        if clock::now() > ready_by {
            bail!("the subscriber did not match within {READY_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(probe);

    let period_s = 1.0 / teleecho_slave_sim::camera::rig::KINECT_RATE_HZ;
    let mut stages: Vec<StageTimes> = Vec::new();
    let mut render_s = Vec::new();
    let mut publish_s = Vec::new();
    let mut bytes = Vec::new();
    let mut depth_points = Vec::new();
    let mut cropped_points = Vec::new();
    let mut skipped: u64 = 0;
    let mut last_capture: Option<f64> = None;
    world.take_render_s();
    let start = clock::now();
    let mut published: u64 = 0;
    while (clock::now() - start).as_secs_f64() < seconds {
        let frame = perception.next_frame()?;
        render_s.push(world.take_render_s());
        let t = clock::now();
        sink.publish(&frame)
            .map_err(|e| anyhow::anyhow!("publish: {e}"))?;
        // As the agent does: the next frame gets the next sequence number, so the
        // receiver's count of gaps and reorderings means what it says.
        perception.mark_published();
        publish_s.push((clock::now() - t).as_secs_f64());
        published += 1;
        if let Some(last) = last_capture {
            let frames_between = ((frame.meta.capture_time_s - last) / period_s).round();
            skipped += (frames_between as u64).saturating_sub(1);
        }
        last_capture = Some(frame.meta.capture_time_s);
        stages.push(frame.stages);
        bytes.push(frame.payload.len() as f64);
        depth_points.push(frame.depth_points as f64);
        cropped_points.push(frame.cropped_points as f64);
    }
    let elapsed_s = (clock::now() - start).as_secs_f64();
    // Let the last frames arrive, then stop the receiver by closing its session.
    std::thread::sleep(Duration::from_millis(300));
    drop(sink);
    let _ = subscriber_session.close().wait();
    let _ = receiver.join();
    let _ = publisher_session.close().wait();
    let received: Vec<Received> = results.try_iter().collect();

    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let latency: Vec<f64> = received.iter().map(|r| r.latency_s).collect();
    let mut decode: Vec<f64> = received.iter().map(|r| r.decode_s).collect();
    let points = mean(&received.iter().map(|r| r.points as f64).collect::<Vec<_>>());
    let lost_in_transit = published.saturating_sub(received.len() as u64);
    let out_of_order = received
        .windows(2)
        .filter(|w| w[1].sequence <= w[0].sequence)
        .count();
    let mean_bytes = mean(&bytes);
    writeln!(
        out,
        "cloud stream, {seconds:.0} s in real time: 2 simulated Kinect v1 at 30 Hz, voxel {:.1} mm, \
         Draco step <= {:.2} mm, speed {}, colour {}",
        options.voxel_m * 1e3,
        options.codec.precision_m * 1e3,
        options.codec.encode_speed,
        if options.codec.colour { "on" } else { "off" }
    )?;
    writeln!(
        out,
        "frames published {published} in {elapsed_s:.1} s ({:.2} Hz); camera frames never published {skipped}; \
         received {}, lost in transit {lost_in_transit}, out of order {out_of_order}",
        published as f64 / elapsed_s,
        received.len()
    )?;
    writeln!(
        out,
        "points per frame: {:.0} with depth, {:.0} in the region, {points:.0} sent ({:.1}% of the region)",
        mean(&depth_points),
        mean(&cropped_points),
        100.0 * points / mean(&cropped_points).max(1.0)
    )?;
    writeln!(
        out,
        "payload {:.1} kB per frame, {:.2} bits per point, {:.2} Mbit/s",
        mean_bytes / 1e3,
        mean_bytes * 8.0 / points.max(1.0),
        mean_bytes * 8.0 * published as f64 / elapsed_s / 1e6
    )?;
    writeln!(
        out,
        "capture-to-decoded latency: p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        quantile_ms(&latency, 0.5),
        quantile_ms(&latency, 0.99),
        quantile_ms(&latency, 1.0)
    )?;
    writeln!(
        out,
        "{:<34} {:>9} {:>9}",
        "stage (per frame, both cameras)", "p50 ms", "p99 ms"
    )?;
    let mut column = |name: &str, values: &mut Vec<f64>| -> std::io::Result<()> {
        writeln!(
            out,
            "{name:<34} {:>9.2} {:>9.2}",
            quantile_ms(values, 0.5),
            quantile_ms(values, 0.99)
        )
    };
    column("render (scene + 2 rasters + noise)", &mut render_s)?;
    column(
        "deproject + transform + crop + merge",
        &mut stages.iter().map(|s| s.deproject_s).collect(),
    )?;
    column(
        "voxel downsample",
        &mut stages.iter().map(|s| s.downsample_s).collect(),
    )?;
    column(
        "draco encode + metadata",
        &mut stages.iter().map(|s| s.encode_s).collect(),
    )?;
    column("zenoh put", &mut publish_s)?;
    column("receive side: draco decode", &mut decode)?;
    Ok(())
}
