//! The simulated ambulance's camera pipeline in virtual time: frames rendered back to back
//! on demand, deterministic for a seed. The Draco benchmark and the tests take real frames
//! of the default scene from it.

use anyhow::Context;
use teleecho_link::clock;
use teleecho_slave_agent::CloudSettings;
use teleecho_slave_agent::perception::Perception;
use teleecho_slave_sim::WorldOptions;
use teleecho_slave_sim::drivers::{SimAmbulance, SimCameraOptions};

/// The pipeline over the simulated cameras of `world` (options `cameras`, run in virtual
/// time whatever they say), with the stream settings `cloud`.
pub fn virtual_perception(
    world: &WorldOptions,
    cloud: &CloudSettings,
    cameras: &SimCameraOptions,
) -> anyhow::Result<Perception> {
    let cameras = SimCameraOptions {
        real_time: false,
        ..cameras.clone()
    };
    let epoch = clock::now();
    let hardware = SimAmbulance::build(world, Some(&cameras), clock::now, epoch)?.hardware;
    let rig = hardware
        .cameras
        .context("the simulated ambulance has no cameras")?;
    Ok(cloud.perception(rig, &hardware.model.bed_from_robot_base, epoch)?)
}
