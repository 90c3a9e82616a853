// `lsf sim-stats`: point statistics of a KITTI-format dataset root, real or simulated
// (lib/sim/sim_stats.h; docs/simulator.md compares real KITTI with the simulated domains).
#include <cstdio>

#include "apps/cli.h"
#include "lib/core/check.h"
#include "lib/io/kitti.h"
#include "lib/io/point_cloud.h"
#include "lib/sim/sim_stats.h"

static int run_sim_stats(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--root", "--frames", "--velodyne-dir", "--points", "--format"}, {"--help"});
    if (a.has("--help")) {
        std::printf(
            "usage: lsf sim-stats --root ROOT [--frames N] [--velodyne-dir velodyne]\n"
            "       lsf sim-stats --points FILE [--format kitti|nuscenes]   (one cloud, no labels)\n"
            "  prints points per beam (ring files, else scan order, else K-means), the range histogram,\n"
            "  the ground fraction and the points inside Car labels by distance, over the first N frames\n");
        return 0;
    }
    if (a.has("--points")) {
        std::string path = a.str("--points"), fmt = a.str("--format", "kitti");
        LSF_CHECK(fmt == "kitti" || fmt == "nuscenes", "sim-stats: --format must be kitti or nuscenes, got '%s'",
                  fmt.c_str());
        lsf::PointCloud pc = fmt == "nuscenes" ? lsf::read_nuscenes_bin(path) : lsf::read_kitti_velodyne(path);
        std::fputs(lsf::sim::format_stats(lsf::sim::cloud_stats({pc}), path).c_str(), stdout);
        return 0;
    }
    std::string root = a.str("--root");
    lsf::sim::DatasetStats s =
        lsf::sim::dataset_stats(root, int(a.integer("--frames", 0, 0, 100000000)), a.str("--velodyne-dir", "velodyne"));
    std::fputs(lsf::sim::format_stats(s, root).c_str(), stdout);
    return 0;
}

LSF_COMMAND("sim-stats", "point statistics of a dataset (beams, ranges, ground, points per car)", run_sim_stats);
