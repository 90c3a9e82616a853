# Waymo-like world (docs/simulator.md; paper Table I): 64 beams over [-17.6, 2.4] deg, 2258 points
# per beam, sensor 2.2 m above the road, 75 m range, labels all around (360 deg).
# Car sizes: Waymo statistics of 'Train in Germany, Test in the USA' (4.80 x 2.11 x 1.79 m).
sensor:
  name: waymo-like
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
  clutter: {buildings: [2, 8], walls: [0, 4], poles: [5, 20], trees: [5, 20]}
  parked_fraction: 0.4
  ground: {slope_deg_max: 2.0, roughness: 0.03}
