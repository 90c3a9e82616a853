// Point statistics of a KITTI-format dataset root, real or simulated (`lsf sim-stats`,
// docs/simulator.md): points per beam (ring files, else the scan order of a raw spinning-LiDAR
// file, else elevation K-means; lib/beams), the horizontal-range histogram, the fraction of
// ground points (a plane fitted per frame around the densest height near the sensor) and the
// points inside each labelled Car box against its distance. Used to compare simulated domains
// with real scans.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lib/io/point_cloud.h"

namespace lsf::sim {

struct DatasetStats {
    int frames = 0;
    double points_per_frame = 0;
    std::string beam_source;                 // ring, scan or kmeans (of the first frame)
    std::vector<double> points_per_beam;     // (B,) mean per frame, index 0 = highest beam
    std::vector<double> range_edges;         // (K + 1,) horizontal range bin edges, m
    std::vector<double> range_fraction;      // (K,) fraction of all points
    double ground_fraction = 0;              // of all points
    std::vector<double> car_edges;           // (J + 1,) distance bin edges of Car centres, m
    std::vector<int64_t> cars;               // (J,) Car labels per bin
    std::vector<double> car_points;          // (J,) mean points inside those boxes
};

// Ground points of one cloud: |z - plane(x, y)| < band, the plane fitted by least squares to
// the points within 0.3 m of the densest 5 cm height bin among returns at 3-30 m (and 3-40 m
// for the fit). Returns the count; *plane = (a, b, c) with z = a x + b y + c when not null.
int64_t count_ground_points(const PointCloud& pc, double band = 0.2, std::vector<double>* plane = nullptr);

// Statistics over the first max_frames frames (all when <= 0) of root/training/<velodyne_dir>.
DatasetStats dataset_stats(const std::string& root, int max_frames = 0, const std::string& velodyne_dir = "velodyne");

// The same statistics of loose clouds without labels (e.g. a nuScenes sweep with its ring field).
DatasetStats cloud_stats(const std::vector<PointCloud>& clouds);

// A plain-text report (the format `lsf sim-stats` prints).
std::string format_stats(const DatasetStats& s, const std::string& title);

}  // namespace lsf::sim
