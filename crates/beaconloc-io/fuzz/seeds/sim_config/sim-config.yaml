# A simulator configuration for `beaconloc simulate --config FILE --out DIR --seed N`.
#
# Every key is optional when `preset:` is given: the preset is the base and
# what is written here overrides it, field by field; lists (beacons, points,
# walls, kidnaps...) replace the preset's list. Without `preset:` the
# defaults are those of `SimConfig::default()` and `beacons:` is required.
# Unknown keys are errors. Units: metres, seconds, radians, dB / dBm.
#
# This file describes a small two-room flat from scratch (no preset).

name: two-room-flat
description: two rooms and a hall, four beacons, a kidnapping

# [x_min, y_min, x_max, y_max]: the fingerprint survey's grid area.
area: [0.0, 0.0, 10.0, 6.0]

beacons:
  # rssi_at_1m / path_loss_exponent are the TRUE model (the localizer is
  # not told it unless known_model: true writes it to beacons.csv).
  - {id: A, x: 0.2, y: 0.2, z: 2.0, rssi_at_1m: -58.5, path_loss_exponent: 2.1}
  - {id: B, x: 5.8, y: 0.2, z: 2.0, rssi_at_1m: -60.0, path_loss_exponent: 1.9}
  - {id: C, x: 0.2, y: 5.8, z: 2.0, rssi_at_1m: -59.2, path_loss_exponent: 2.3}
  - {id: D, x: 9.8, y: 5.8, z: 2.0, rssi_at_1m: -61.0, path_loss_exponent: 2.0, known_model: true}

floor_plan:
  # Materials: drywall 3, glass 2, wood 3, brick 8, concrete 12, metal 20,
  # shelf 5 dB per wall crossed; or give attenuation_db instead.
  rooms:
    - name: outer
      min: [0.0, 0.0]
      max: [10.0, 6.0]
      material: brick
    - name: living room
      min: [0.0, 0.0]
      max: [6.0, 6.0]
      label_only: true          # a label: its walls are given below
    - name: hall
      min: [6.0, 0.0]
      max: [10.0, 6.0]
      label_only: true
  walls:
    # The partition at x = 6 with a 1 m door 2.5 m from its south end.
    - {from: [6.0, 0.0], to: [6.0, 6.0], material: drywall, gaps: [[2.5, 1.0]]}
    # A glass cabinet.
    - {from: [8.0, 4.0], to: [9.5, 4.0], attenuation_db: 2.5}
  corridors: []               # e.g. {name: c, min: [0, 0], max: [20, 1.5], material: concrete}

radio:
  sigma_db: 1.5               # receiver noise, per packet
  loss_prob: 0.1
  floor_dbm: -98.0            # sensitivity
  adv_interval_s: 0.1         # + uniform 0..adv_jitter_s BLE advertising delay
  adv_jitter_s: 0.01
  rx_offset_db: -2.0          # this receiver reads 2 dB low
  rx_z_m: 0.3                 # receiver height
  integer_dbm: true
  shadowing:                  # Gudmundson: exp(-d / decorrelation_m), a field over position
    sigma_db: 3.0
    decorrelation_m: 2.0
    modes: 512
    # building_seed: 7        # the building's own shadowing, the same on every --seed (default: drawn from --seed)
  fading:                     # Rician, K(d) = rician_k * d^-k_distance_exponent; enabled: false turns it off
    rician_k: 4.0
    k_distance_exponent: 0.5
  channel_offsets_db: [0.0, -1.5, 1.0]   # channels 37, 38, 39
  scan:                       # listen window_s, then deaf for gap_s + U(0, gap_jitter_s)
    window_s: 1.0
    gap_s: 0.1
    gap_jitter_s: 0.1

route:
  start: [1.0, 1.0, 0.0]      # [x, y, theta]
  points: [[4.0, 1.0], [4.0, 4.5], [5.0, 3.0], [8.0, 3.0], [8.0, 1.0], [7.0, 5.0]]
  dwell_s: 5.0                # parked at the start and at every point
  speed_mps: 0.4
  turn_rate_rps: 0.8
  truth_rate_hz: 10.0
  odom_rate_hz: 20.0
  kidnaps:                    # carried to `to` at t, no odometry of the jump
    - {t: 40.0, to: [2.0, 5.0, -1.57]}

odometry:
  alpha: [0.01, 0.005, 0.01, 0.005]     # thesis motion model noise
  wheel_radius_error: 0.01              # or translation_scale / rotation_scale
  track_width_error: 0.02

calibration:                  # samples at known distances, line of sight
  distances_m: [0.5, 1.0, 2.0, 3.0, 4.0, 5.0]
  samples: 30
  # heading_rad: 0.0          # default: the direction with the most line of sight

fingerprints:
  spacing_m: 0.5
  samples: 5
