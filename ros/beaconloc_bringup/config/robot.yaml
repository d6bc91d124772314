# beaconloc on a real robot: BLE beacons scanned by the robot's own adapter
# (`scan:=true`) or published on location_tag by another node, fused with
# the wheel odometry on /odom by the particle filter. Every parameter is
# documented in docs/ros2.md; this file is checked by the test suite
# (crates/beaconloc-ros/tests/bringup.rs), so it stays valid.
beacon_localization:
  ros__parameters:
    robot: ""                 # topics under /<robot>/beacon_localization
    method: pf
    filter: ab
    map_frame: map
    odom_frame: odom
    base_frame: base_link
    beacons_file: ""          # set by the launch argument beacons_file
    group_id: 0               # your beacons' advertising group; 0: all
    calibrate: per-beacon
    particles: 2000
    likelihood: rssi
    use_odometry: true
    odom_topic: odom
    tick_latency_s: 0.2       # inputs wait this long, so late ones still go in in order
    map_file: ""              # a map.yaml to publish on /map
    radio_map_file: ""        # a radiomap.csv (beaconloc radiomap build) for the particle filter
    publish_tf: true          # false when robot_localization publishes map -> odom
