# nuScenes-like urban domain (docs/simulator.md): the nuscenes-like sensor (32 beams, 360 deg
# labels) and car sizes with the "urban" scene model and parametric vehicles (Boston and
# Singapore streets: tighter curves, many junctions).
sensor:
  name: nuscenes-like-urban
  beams: 32
  elevation_deg: {min: -30.0, max: 10.0}
  points_per_beam: 1084
  azimuth_fov_deg: [-180, 180]
  mount_height: 1.84
  min_range: 1.0
  max_range: 70.0
  range_noise_std: 0.03
  dropout: 0.08
  intensity_noise_std: 0.03
scene:
  label_fov_deg: [-180, 180]
  label_max_range: 60.0
  classes:
    Car:        {count: [5, 25], length: [4.63, 0.35], width: [1.97, 0.12], height: [1.74, 0.12]}
    Pedestrian: {count: [0, 12], length: [0.80, 0.15], width: [0.60, 0.10], height: [1.75, 0.12]}
    Cyclist:    {count: [0, 3],  length: [1.76, 0.20], width: [0.60, 0.10], height: [1.73, 0.10]}
  clutter: {buildings: [4, 10], walls: [0, 4], poles: [8, 24], trees: [10, 30]}
  parked_fraction: 0.4
  ground: {slope_deg_max: 2.0, roughness: 0.03}
  model: urban
  vehicles: {model: parametric, glass_dropout: 0.8, mix: {sedan: 0.4, hatchback: 0.2, suv: 0.3, van: 0.1}}
  road: {curvature_max: 0.015, junction_probability: 0.7}
