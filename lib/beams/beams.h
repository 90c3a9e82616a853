// Beam labelling and beam-based downsampling (docs/method.md; LiDAR-Distillation
// pcdet/utils/downsample_utils.py). Labels use the ring convention of the ring files: 0 = the
// highest beam. Sources, in the order `Auto` tries them: the cloud's ring field, the scan order
// of a raw spinning-LiDAR file (docs/method.md: a new beam starts where the azimuth steps from negative to
// non-negative after the +-180 deg wrap), deterministic 1-D K-means on elevation (docs/method.md).
// Downsampling keeps the beams whose ascending rank r = B-1-ring has r % beam_ratio == 0 (every
// 2nd / 4th beam counted from the top, the lowest beam always kept), and with bin_ratio 2 every
// 2nd point of each kept beam in azimuth order (the paper's 32* / 16*).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lib/io/point_cloud.h"

namespace lsf::beams {

enum class BeamMethod { Auto, Ring, Scan, KMeans };
BeamMethod beam_method_from_name(const std::string& name);  // auto, ring, scan, kmeans
const char* beam_method_name(BeamMethod m);

struct BeamLabels {
    std::vector<uint8_t> ring;             // (N,) 0 = highest beam
    int beams = 0;                         // B: ring values are in [0, B)
    BeamMethod method = BeamMethod::Auto;  // the method that produced them
};

// Scan-order split. Fills *ring and returns true when the file passes the checks (at least 2
// segments, every segment crosses +-180 deg, mean elevation strictly decreasing, and
// segments == expected_beams when expected_beams > 0); otherwise returns false with *why set.
bool scan_order_labels(const PointCloud& pc, int expected_beams, std::vector<uint8_t>* ring, std::string* why);

// Exact 1-D Lloyd K-means on elevation, quantile initialisation, ties to the lower centroid,
// at most 300 iterations. Deterministic. Returns ring labels (0 = highest centroid).
std::vector<uint8_t> kmeans_elevation_labels(const PointCloud& pc, int beams);

// Labels with `method`; Auto = ring field, else scan order, else K-means with kmeans_beams.
// A ring field numbered from the bottom (nuScenes: ring 0 = lowest) is detected from the mean
// elevations of its first and last ring and flipped to the top-first convention.
// A forced method that cannot apply throws lsf::Error saying why (e.g. Scan on a cropped file).
// scan_beams > 0 demands that many scan segments.
BeamLabels label_beams(const PointCloud& pc, BeamMethod method = BeamMethod::Auto, int kmeans_beams = 64,
                       int scan_beams = 0);

struct DownsampleStats {
    int beams_found = 0, beams_kept = 0;
    int64_t points_in = 0, points_kept = 0;
};

// Keeps beams and points as described above; the result's ring is renumbered 0..kept-1 (0 =
// highest kept beam) and the points keep their file order. beam_ratio >= 1, bin_ratio >= 1.
PointCloud downsample_beams(const PointCloud& pc, const BeamLabels& labels, int beam_ratio, int bin_ratio,
                            DownsampleStats* stats = nullptr);

// label_beams + downsample_beams to `target_beams` (labels.beams must be a multiple of it);
// halve = bin_ratio 2.
PointCloud downsample_to(const PointCloud& pc, int target_beams, bool halve, BeamMethod method = BeamMethod::Auto,
                         DownsampleStats* stats = nullptr);

}  // namespace lsf::beams
