"""Launches `beaconloc ros` (BLE beacon localization) on a ROS 2 robot.

    ros2 launch beaconloc_bringup beaconloc.launch.py beacons_file:=/path/beacons.csv
    ros2 launch beaconloc_bringup beaconloc.launch.py beacons_file:=... scan:=true adapter:=hci0

Arguments:
  beacons_file  beacons.csv with the beacons' ids, positions and models (required)
  params_file   ROS 2 parameter file (default: this package's config/robot.yaml;
                config/fused.yaml puts beaconloc in nav2_amcl's place)
  scan          true: scan BLE here with BlueZ and publish location_tag;
                false: subscribe location_tag from another node (default)
  adapter       Bluetooth adapter for scan:=true (default: hci0)
  beaconloc     the beaconloc binary (default: `beaconloc` on PATH; build it with
                cargo install --path crates/beaconloc-cli --features ros)

The node is the `beaconloc` binary, a DDS participant of its own (RustDDS), so
it is started as a process rather than a composable node; ROS_DOMAIN_ID is
inherited.
"""
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration


def _node(context, *args, **kwargs):
    get = lambda name: LaunchConfiguration(name).perform(context)
    cmd = [get("beaconloc"), "ros", "--params", get("params_file"), "--beacons", get("beacons_file")]
    if get("scan").lower() in ("true", "1", "yes"):
        cmd += ["--scan", "--adapter", get("adapter")]
    return [ExecuteProcess(cmd=cmd, output="screen", name="beacon_localization")]


def generate_launch_description():
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return LaunchDescription([
        DeclareLaunchArgument("beacons_file", description="beacons.csv: ids, positions, models"),
        DeclareLaunchArgument("params_file", default_value=os.path.join(here, "config", "robot.yaml")),
        DeclareLaunchArgument("scan", default_value="false"),
        DeclareLaunchArgument("adapter", default_value="hci0"),
        DeclareLaunchArgument("beaconloc", default_value="beaconloc"),
        OpaqueFunction(function=_node),
    ])
