# beaconloc in nav2_amcl's place: the laser + BLE localizer (thesis 5.6)
# on /scan and the latched /map from nav2's map_server, odometry from tf
# as nav2_amcl reads it, a managed node that configures and activates
# itself. Launch with params_file:=<this file> (and scan:=true to scan BLE
# on the robot's adapter). Every parameter is documented in docs/ros2.md;
# the test suite loads this file (crates/beaconloc-cli/tests/ros.rs).
beacon_localization:
  ros__parameters:
    localizer: fused
    beacons_file: ""          # set by the launch argument beacons_file
    walls_file: ""            # a scenario folder whose walls the RSSI crosses; empty: free-space path loss or radio_map_file
    radio_map_file: ""        # a radiomap.csv (beaconloc radiomap build) for the BLE likelihood
    particles: 1000           # the BLE filter beside AMCL
    group_id: 0
    odom_source: tf           # odom -> base_link on /tf, as nav2_amcl
    scan_topic: scan
    map_topic: /map
    managed: true             # lifecycle services, as nav2's lifecycle_manager expects
    autostart: true
    # nav2_amcl's names and defaults:
    min_particles: 500
    max_particles: 2000
    pf_err: 0.05
    pf_z: 0.99
    recovery_alpha_slow: 0.001
    recovery_alpha_fast: 0.1
    laser_model_type: likelihood_field
    z_hit: 0.5
    z_rand: 0.5
    sigma_hit: 0.2
    max_beams: 60
    laser_max_range: -1.0
    alpha1: 0.2
    alpha2: 0.2
    alpha3: 0.2
    alpha4: 0.2
    update_min_d: 0.25
    update_min_a: 0.2
    transform_tolerance: 1.0
    set_initial_pose: false
    initial_pose: {x: 0.0, y: 0.0, z: 0.0, yaw: 0.0}
