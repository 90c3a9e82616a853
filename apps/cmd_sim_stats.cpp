// `lsf sim-stats`: point statistics of a KITTI-format dataset root, real or simulated
// (lib/sim/sim_stats.h; docs/simulator.md compares real KITTI with the simulated domains).
#include <cstdio>

#include "apps/cli.h"
#include "lib/sim/sim_stats.h"

static int run_sim_stats(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--root", "--frames", "--velodyne-dir"}, {"--help"});
    if (a.has("--help")) {
        std::printf(
            "usage: lsf sim-stats --root ROOT [--frames N] [--velodyne-dir velodyne]\n"
            "  prints points per beam (ring files, else scan order, else K-means), the range histogram,\n"
            "  the ground fraction and the points inside Car labels by distance, over the first N frames\n");
        return 0;
    }
    std::string root = a.str("--root");
    lsf::sim::DatasetStats s =
        lsf::sim::dataset_stats(root, int(a.integer("--frames", 0)), a.str("--velodyne-dir", "velodyne"));
    std::fputs(lsf::sim::format_stats(s, root).c_str(), stdout);
    return 0;
}

LSF_COMMAND("sim-stats", "point statistics of a dataset (beams, ranges, ground, points per car)", run_sim_stats);
