# nuScenes-like world (docs/simulator.md; paper Table I): 32 beams over [-30, 10] deg, 1084 points
# per beam, 1.84 m above the road, 70 m range, labels all around (360 deg).
# Car sizes: nuScenes statistics (4.63 x 1.97 x 1.74 m).
sensor:
  name: nuscenes-like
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
  clutter: {buildings: [2, 8], walls: [0, 4], poles: [5, 20], trees: [5, 20]}
  parked_fraction: 0.4
  ground: {slope_deg_max: 2.0, roughness: 0.03}
