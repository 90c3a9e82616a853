// Dataset point statistics (sim_stats.h).
#include "lib/sim/sim_stats.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "lib/beams/beams.h"
#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/kitti_dataset.h"

namespace lsf::sim {

int64_t count_ground_points(const PointCloud& pc, double band, std::vector<double>* plane) {
    const int n_bins = 100;  // 5 cm bins over z in [-4, 1)
    std::vector<int64_t> hist(n_bins, 0);
    for (int64_t i = 0; i < pc.size(); ++i) {
        const float* p = pc.point(i);
        double r = std::hypot(p[0], p[1]);
        int b = int(std::floor((p[2] + 4.0) / 0.05));
        if (r >= 3 && r <= 30 && b >= 0 && b < n_bins) ++hist[size_t(b)];
    }
    int best = int(std::max_element(hist.begin(), hist.end()) - hist.begin());
    double g0 = -4.0 + (best + 0.5) * 0.05;
    // Least squares z = a x + b y + c over the points near g0 (normal equations, 3 x 3).
    double m[3][4] = {};
    for (int64_t i = 0; i < pc.size(); ++i) {
        const float* p = pc.point(i);
        double r = std::hypot(p[0], p[1]);
        if (r < 3 || r > 40 || std::fabs(p[2] - g0) > 0.3) continue;
        double v[3] = {p[0], p[1], 1.0};
        for (int a = 0; a < 3; ++a) {
            for (int b = 0; b < 3; ++b) m[a][b] += v[a] * v[b];
            m[a][3] += v[a] * p[2];
        }
    }
    double coef[3] = {0, 0, g0};
    bool ok = m[2][2] >= 10;
    for (int c = 0; c < 3 && ok; ++c) {  // Gauss-Jordan with partial pivoting
        int piv = c;
        for (int r = c + 1; r < 3; ++r)
            if (std::fabs(m[r][c]) > std::fabs(m[piv][c])) piv = r;
        if (std::fabs(m[piv][c]) < 1e-9 * (1 + m[2][2])) ok = false;
        if (!ok) break;
        std::swap(m[c], m[piv]);
        for (int r = 0; r < 3; ++r) {
            if (r == c) continue;
            double f = m[r][c] / m[c][c];
            for (int k = c; k < 4; ++k) m[r][k] -= f * m[c][k];
        }
    }
    if (ok)
        for (int c = 0; c < 3; ++c) coef[c] = m[c][3] / m[c][c];
    int64_t count = 0;
    for (int64_t i = 0; i < pc.size(); ++i) {
        const float* p = pc.point(i);
        if (std::fabs(p[2] - (coef[0] * p[0] + coef[1] * p[1] + coef[2])) < band) ++count;
    }
    if (plane) *plane = {coef[0], coef[1], coef[2]};
    return count;
}

namespace {

int bin_of(const std::vector<double>& e, double v) {
    for (size_t k = 0; k + 1 < e.size(); ++k)
        if (v >= e[k] && v < e[k + 1]) return int(k);
    return -1;
}

// Running sums of DatasetStats (finish() turns them into means and fractions).
struct Accumulator {
    DatasetStats s;
    int64_t total = 0, ground = 0;
    Accumulator() {
        s.range_edges = {0, 5, 10, 15, 20, 30, 40, 50, 60, 80, 1000};
        s.car_edges = {0, 10, 20, 30, 40, 50, 70};
        s.range_fraction.assign(s.range_edges.size() - 1, 0);
        s.cars.assign(s.car_edges.size() - 1, 0);
        s.car_points.assign(s.car_edges.size() - 1, 0);
    }
    // One cloud (ring set or not) and its Car boxes (LiDAR frame); where names it in errors.
    void add(const PointCloud& pc, const std::vector<Box3D>& cars, const std::string& where) {
        beams::BeamLabels bl;
        try {
            bl = beams::label_beams(pc);
        } catch (const Error& e) {
            LSF_FAIL("%s: %s", where.c_str(), e.what());
        }
        if (s.beam_source.empty()) s.beam_source = beams::beam_method_name(bl.method);
        if (int(s.points_per_beam.size()) < bl.beams) s.points_per_beam.resize(size_t(bl.beams), 0);
        for (uint8_t r : bl.ring) s.points_per_beam[r] += 1;
        for (int64_t i = 0; i < pc.size(); ++i) {
            const float* p = pc.point(i);
            int b = bin_of(s.range_edges, std::hypot(p[0], p[1]));
            if (b >= 0) s.range_fraction[size_t(b)] += 1;
        }
        total += pc.size();
        ground += count_ground_points(pc);
        const std::vector<int> in = count_points_in_boxes(pc.data.data(), size_t(pc.size()), size_t(pc.dim), cars);
        for (size_t c = 0; c < cars.size(); ++c) {
            int k = bin_of(s.car_edges, std::hypot(cars[c].x, cars[c].y));
            if (k < 0) continue;
            ++s.cars[size_t(k)];
            s.car_points[size_t(k)] += double(in[c]);
        }
        ++s.frames;
    }
    DatasetStats finish() {
        LSF_CHECK(s.frames > 0, "sim-stats: no frames");
        s.points_per_frame = double(total) / s.frames;
        for (double& v : s.points_per_beam) v /= s.frames;
        for (double& v : s.range_fraction) v /= double(std::max<int64_t>(1, total));
        s.ground_fraction = double(ground) / double(std::max<int64_t>(1, total));
        for (size_t k = 0; k < s.cars.size(); ++k)
            if (s.cars[k] > 0) s.car_points[k] /= double(s.cars[k]);
        return s;
    }
};

}  // namespace

DatasetStats dataset_stats(const std::string& root, int max_frames, const std::string& velodyne_dir) {
    namespace fs = std::filesystem;
    const std::string base = root + "/training/";
    std::vector<std::string> ids = list_frame_ids(base + velodyne_dir);
    LSF_CHECK(!ids.empty(), "sim-stats: no frames in %s%s", base.c_str(), velodyne_dir.c_str());
    if (max_frames > 0 && int(ids.size()) > max_frames) ids.resize(size_t(max_frames));
    Accumulator acc;
    for (const std::string& id : ids) {
        std::string vpath = base + velodyne_dir + "/" + id + ".bin", rpath = base + "ring/" + id + ".bin";
        PointCloud pc = read_kitti_velodyne(vpath);
        if (fs::exists(rpath)) pc.ring = read_kitti_ring(rpath, pc.size());
        std::vector<Box3D> cars;
        std::string lpath = base + "label_2/" + id + ".txt", cpath = base + "calib/" + id + ".txt";
        if (fs::exists(lpath) && fs::exists(cpath)) {
            Calib calib = read_kitti_calib(cpath);
            for (const KittiObject& o : read_kitti_label(lpath))
                if (o.type == "Car") cars.push_back(camera_to_lidar(o.box, calib));
        }
        acc.add(pc, cars, vpath);
    }
    return acc.finish();
}

DatasetStats cloud_stats(const std::vector<PointCloud>& clouds) {
    Accumulator acc;
    for (size_t i = 0; i < clouds.size(); ++i) acc.add(clouds[i], {}, "cloud " + std::to_string(i));
    return acc.finish();
}

std::string format_stats(const DatasetStats& s, const std::string& title) {
    std::string o = strprintf("sim-stats: %s\n  frames %d, %.0f points per frame, ground fraction %.3f\n",
                              title.c_str(), s.frames, s.points_per_frame, s.ground_fraction);
    o += strprintf("  points per beam (%zu beams from %s; top first, mean per frame):\n", s.points_per_beam.size(),
                   s.beam_source.c_str());
    for (size_t b = 0; b < s.points_per_beam.size(); ++b)
        o += strprintf("%s%6.0f%s", b % 16 == 0 ? "   " : "", s.points_per_beam[b],
                       b % 16 == 15 || b + 1 == s.points_per_beam.size() ? "\n" : "");
    o += "  horizontal range histogram (fraction of points):\n";
    for (size_t k = 0; k < s.range_fraction.size(); ++k)
        o += strprintf("    [%3.0f, %4.0f) m  %.3f\n", s.range_edges[k], s.range_edges[k + 1], s.range_fraction[k]);
    o += "  Car labels: mean points inside the box by distance:\n";
    for (size_t k = 0; k < s.cars.size(); ++k)
        o += strprintf("    [%2.0f, %2.0f) m  %4lld cars  %7.1f points\n", s.car_edges[k], s.car_edges[k + 1],
                       (long long)s.cars[k], s.car_points[k]);
    return o;
}

}  // namespace lsf::sim
