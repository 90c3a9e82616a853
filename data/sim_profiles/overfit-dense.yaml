# Dense-traffic test profile for the overfit check (tests/apps/test_train.cpp, docs/training.md
# "Tests"): a 32-beam front-facing sensor mounted 2.5 m high (a van roof: it sees over the nearer
# cars, so fewer are occluded) and 16-20 cars per frame within 36 m of the labelled +-45 deg,
# mostly parked. With --seed 45 its first 4 frames hold 50 KITTI-moderate cars (2-D height > 25 px,
# occlusion <= 1, truncation <= 0.3), enough for the devkit's AP_R40 to reach 100 (it caps at
# (G - 1) / 40 below G = 41). Not a kitti-like world: a 1.73 m mount gives <= 38 on 4 frames.
sensor:
  name: overfit-dense
  beams: 32
  elevation_deg: {min: -23.6, max: 3.2}
  points_per_beam: 700
  azimuth_fov_deg: [-50, 50]
  mount_height: 2.5
  min_range: 2.5
  max_range: 60.0
  range_noise_std: 0.02
  dropout: 0.03
  intensity_noise_std: 0.03
scene:
  label_fov_deg: [-45, 45]
  label_max_range: 36.0
  classes:
    Car: {count: [16, 20], length: [3.89, 0.40], width: [1.62, 0.12], height: [1.53, 0.12]}
    Pedestrian: {count: [0, 0]}
    Cyclist: {count: [0, 0]}
  clutter: {buildings: [1, 3], walls: [0, 1], poles: [2, 6], trees: [2, 6]}
  parked_fraction: 0.6
  ground: {slope_deg_max: 0.5, roughness: 0.02}
