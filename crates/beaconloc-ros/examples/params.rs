//! The node's ROS 2 parameter file, parsed and resolved without ROS (no
//! cargo features needed): the YAML a `ros2 run ... --ros-args
//! --params-file` would get, turned into the localizer's configuration,
//! and a misspelt value, which is an error naming the parameter.
//!
//! Run with `cargo run --release -p beaconloc-ros --example params`.

use beaconloc_ros::params::NodeParams;

const PARAMS: &str = "
/robot1/beacon_localization:
  ros__parameters:
    robot: robot1
    method: pf
    filter: kalman
    particles: 500
    group_id: 42
    rssi_at_1m: -61.0
    path_loss_exponent: 2.2
";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let settings = NodeParams::from_yaml(PARAMS)?.validate()?;
    println!("namespace {}, odometry from {}", settings.namespace, settings.odom_topic);
    println!(
        "method {} with filter {}, {} particles, seed {}",
        settings.method.label(),
        settings.config.filter.label(),
        settings.config.pf.core.n_particles,
        settings.config.pf.seed
    );
    let m = settings.default_model;
    println!("default model A = {} dBm, n = {}; group id {:?}", m.rssi_at_1m_dbm, m.path_loss_exponent, settings.group_id);

    let typo = PARAMS.replace("filter: kalman", "filter: kalmann");
    match NodeParams::from_yaml(&typo)?.validate() {
        Ok(_) => println!("`filter: kalmann` was accepted"),
        Err(e) => println!("`filter: kalmann` is refused: {e}"),
    }
    Ok(())
}
