# KITTI-like world (docs/simulator.md; paper Table I): Velodyne HDL-64E, 64 beams over [-23.6, 3.2] deg,
# 1863 points per beam, 1.73 m above the road, 120 m range; labels only in the front camera
# (about +-45 deg). The HDL-64E elevations are not uniform: an upper block of 32 lasers at about
# 0.36 deg spacing and a lower block of 32 at about 0.49 deg, listed below (top first).
# Car sizes: KITTI statistics (3.89 x 1.62 x 1.53 m).
sensor:
  name: kitti-like
  beams: 64
  elevation_deg: [3.2, 2.839, 2.477, 2.116, 1.755, 1.394, 1.032, 0.671, 0.3097, -0.05161, -0.4129,
                  -0.7742, -1.135, -1.497, -1.858, -2.219, -2.581, -2.942, -3.303, -3.665, -4.026,
                  -4.387, -4.748, -5.11, -5.471, -5.832, -6.194, -6.555, -6.916, -7.277, -7.639, -8,
                  -8.5, -8.987, -9.474, -9.961, -10.45, -10.94, -11.42, -11.91, -12.4, -12.88, -13.37,
                  -13.86, -14.35, -14.83, -15.32, -15.81, -16.29, -16.78, -17.27, -17.75, -18.24,
                  -18.73, -19.22, -19.7, -20.19, -20.68, -21.16, -21.65, -22.14, -22.63, -23.11, -23.6]
  points_per_beam: 1863
  azimuth_fov_deg: [-180, 180]
  mount_height: 1.73
  min_range: 2.5
  max_range: 120.0
  range_noise_std: 0.02
  dropout: 0.03
  intensity_noise_std: 0.03
scene:
  label_fov_deg: [-45, 45]
  label_max_range: 70.0
  classes:
    Car:        {count: [3, 14], length: [3.89, 0.40], width: [1.62, 0.12], height: [1.53, 0.12]}
    Pedestrian: {count: [0, 5],  length: [0.80, 0.15], width: [0.60, 0.10], height: [1.75, 0.12]}
    Cyclist:    {count: [0, 2],  length: [1.76, 0.20], width: [0.60, 0.10], height: [1.73, 0.10]}
  clutter: {buildings: [2, 8], walls: [0, 4], poles: [5, 20], trees: [5, 20]}
  parked_fraction: 0.5
  ground: {slope_deg_max: 2.0, roughness: 0.03}
