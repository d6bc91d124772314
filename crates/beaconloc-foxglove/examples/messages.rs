//! One step of a scenario as the Foxglove messages the live view sends,
//! built and encoded without a server: simulate the thesis's lab, run the
//! particle filter over it, and turn the map, one estimate and the ground
//! truth at that time into `foxglove.SceneUpdate`, `PoseInFrame` and
//! `FrameTransforms` messages (protobuf).
//!
//! Run with `cargo run --release -p beaconloc-foxglove --example messages`.

use std::error::Error;

use beaconloc::pipeline::{self, resolve_models, Calibrate, LocateConfig, Method};
use beaconloc::{sim, PathLossModel};
use beaconloc_foxglove::{convert, topics};
use foxglove::Encode;

fn main() -> Result<(), Box<dyn Error>> {
    let cfg = sim::thesis_lab();
    let (scenario, _) = sim::simulate(&cfg, &cfg.odometry_noise()?, &mut beaconloc::seeded_rng(1))?;
    let models: Vec<PathLossModel> =
        resolve_models(&scenario, PathLossModel::DEFAULT, Calibrate::PerBeacon).into_iter().map(|m| m.0).collect();
    let (poses, _) = pipeline::locate(&scenario, Method::ParticleFilter, &models, &LocateConfig::default(), &mut ())?;
    let estimate = poses.get(poses.len() / 2).ok_or("no estimate")?;
    let truth = scenario.truth.iter().find(|t| t.t_s >= estimate.t_s).ok_or("no truth after the estimate")?;

    let map = convert::map_scene(&scenario.beacons, cfg.area, 0.0).ok_or("the map is not finite")?;
    let pose = convert::estimate_pose(estimate, 0.0).ok_or("the estimate is not finite")?;
    let tf = convert::robot_transform(estimate, 0.0).ok_or("the estimate is not finite")?;
    let truth_msg = convert::truth_pose(truth, 0.0).ok_or("the truth is not finite")?;
    let ids: Vec<&str> = map.entities.iter().map(|e| e.id.as_str()).collect();
    println!("{}: {} entities ({}), {} bytes", topics::MAP, ids.len(), ids.join(", "), encoded(&map)?);
    let p = pose.pose.as_ref().and_then(|p| p.position.as_ref()).ok_or("no position")?;
    println!("{}: t = {:.1} s at ({:.2}, {:.2}) m in `{}`, {} bytes", topics::POSE, estimate.t_s, p.x, p.y, pose.frame_id, encoded(&pose)?);
    println!("{}: {} -> {}, {} bytes", topics::TF, tf.transforms[0].parent_frame_id, tf.transforms[0].child_frame_id, encoded(&tf)?);
    println!("{}: t = {:.1} s at ({:.2}, {:.2}) m, {} bytes", topics::TRUTH, truth.t_s, truth.x_m, truth.y_m, encoded(&truth_msg)?);
    Ok(())
}

/// The message's size in protobuf, as the server sends it.
fn encoded<T: Encode>(msg: &T) -> Result<usize, Box<dyn Error>>
where
    T::Error: 'static,
{
    let mut buf = Vec::new();
    msg.encode(&mut buf)?;
    Ok(buf.len())
}
