# Waymo-like urban domain (docs/simulator.md): the waymo-like sensor (64 beams, 2.2 m mount,
# 360 deg labels) and its larger US-fleet car sizes with the "urban" scene model and parametric
# vehicles; more SUVs and vans than the European domains.
sensor:
  name: waymo-like-urban
  beams: 64
  elevation_deg: {min: -17.6, max: 2.4}
  points_per_beam: 2258
  azimuth_fov_deg: [-180, 180]
  mount_height: 2.2
  min_range: 1.0
  max_range: 75.0
  range_noise_std: 0.02
  dropout: 0.05
  intensity_noise_std: 0.03
scene:
  label_fov_deg: [-180, 180]
  label_max_range: 75.0
  classes:
    Car:        {count: [8, 30], length: [4.80, 0.40], width: [2.11, 0.12], height: [1.79, 0.12]}
    Pedestrian: {count: [0, 10], length: [0.80, 0.15], width: [0.60, 0.10], height: [1.75, 0.12]}
    Cyclist:    {count: [0, 4],  length: [1.76, 0.20], width: [0.60, 0.10], height: [1.73, 0.10]}
  clutter: {buildings: [4, 10], walls: [0, 4], poles: [8, 20], trees: [10, 30]}
  parked_fraction: 0.4
  ground: {slope_deg_max: 2.0, roughness: 0.03}
  model: urban
  vehicles: {model: parametric, glass_dropout: 0.8, mix: {sedan: 0.35, hatchback: 0.1, suv: 0.4, van: 0.15}}
  road: {curvature_max: 0.008, junction_probability: 0.6}
