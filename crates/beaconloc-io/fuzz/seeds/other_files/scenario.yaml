name: s1_thesis_static
description: synthetic scenario from bench/gen_scenario.py
generator:
  script: gen_scenario.py
  version: '1.0'
  argv: [--out, scenarios/s1_thesis_static, --seed, '101', --room, rect, --width, '8', --height, '6', --beacons, '3', --beacon-layout,
    perimeter, --ids, letters, --rssi-at-1m, '-59', --n, '2.0', --rssi-at-1m-spread, '3', --n-spread, '0.3', --sigma, '3',
    --shadow-corr-length, '0', --rician-k, '6', --loss, '0.1', --mode, static, --static-points, '11', --dwell, '20', --speed,
    '0.3', --model-columns, fit, --fp-spacing, '0.5']
seed: 101
room:
  kind: rect
  polygon:
  - [0.0, 0.0]
  - [8.0, 0.0]
  - [8.0, 6.0]
  - [0.0, 6.0]
  interior_walls: []
rx_z: 0.0
beacons_true:
- id: A
  x: 1.915218239367986
  y: 0.05
  z: null
  rssi_at_1m: -59.857
  path_loss_exponent: 2.2662
  fit: [-60.787, 2.2236]
- id: B
  x: 7.95
  y: 3.24855157270132
  z: null
  rssi_at_1m: -59.285
  path_loss_exponent: 2.1149
  fit: [-60.195, 2.0857]
- id: C
  x: 1.4181150939653477
  y: 5.95
  z: null
  rssi_at_1m: -56.785
  path_loss_exponent: 2.2779
  fit: [-57.7, 2.252]
model_columns: fit
radio: {adv_interval: 0.1, adv_jitter: 0.01, loss: 0.1, sigma: 3.0, shadow_corr_length: 0.0, temporal_sigma: 0.0, wall_att: 4.0,
  rician_k: 6.0, floor: -100.0}
trajectory: {mode: static, duration_s: 382.827, speed: 0.3, turn_rate: 0.8, truth_rate: 10.0, path_length_m: 40.218}
static_intervals:
- [0.0, 20.0, 5.9704, 1.157]
- [27.8634, 47.8634, 6.9327, 2.5447]
- [66.521, 86.521, 2.1376, 2.8575]
- [103.8634, 123.8634, 6.1228, 4.0413]
- [146.9181, 166.9181, 0.5219, 2.7028]
- [190.9027, 210.9027, 6.0757, 5.1952]
- [220.8139, 240.8139, 4.1418, 5.1051]
- [254.9521, 274.9521, 2.1627, 1.7782]
- [286.4896, 306.4896, 4.8401, 1.0826]
- [323.3765, 343.3765, 2.2269, 4.2735]
- [362.8269, 382.8269, 7.229, 4.7305]
odometry:
  rate: 20.0
  noise_model: thesis
  alpha: [0.001, 0.0005, 0.001, 0.0005]
  trans_scale: 1.0
  rot_scale: 1.0
  frame: starts at (0,0,0) at t=0; truth pose at t=0 is (5.9704, 1.1570, -0.82294)
  final_drift_m: 0.4714
counts: {advertisements: 10941, received: 9833, calibration: 875, fingerprint_points: 192, fingerprint_rows: 5181}
