#include "apps/bench/sweep_sources.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "apps/sensor_profile_yaml.h"
#include "lib/io/point_cloud.h"
#include "lib/sim/simulator.h"

namespace fs = std::filesystem;

namespace lsf::bench {

std::vector<SweepSource> sweep_sources(const std::string& real_velodyne_dir, int max_profiles) {
    std::vector<SweepSource> out;
    std::vector<std::string> bins;
    if (fs::is_directory(real_velodyne_dir))
        for (const auto& e : fs::directory_iterator(real_velodyne_dir))
            if (e.path().extension() == ".bin") bins.push_back(e.path().string());
    std::sort(bins.begin(), bins.end());
    if (bins.empty()) {
        std::printf("  (no real KITTI scan in %s: the sweep uses simulated frames only)\n", real_velodyne_dir.c_str());
    } else {
        PointCloud pc = read_points_bin(bins.front(), 4);
        out.push_back({"real KITTI " + fs::path(bins.front()).filename().string(), std::move(pc.data)});
    }
    std::vector<std::string> profiles;
    for (const auto& e : fs::directory_iterator(std::string(LSF_SOURCE_DIR) + "/data/sensors"))
        if (e.path().extension() == ".yaml") profiles.push_back(e.path().string());
    std::sort(profiles.begin(), profiles.end());
    if (int(profiles.size()) > max_profiles) profiles.resize(size_t(max_profiles));
    for (const std::string& p : profiles) {
        const sim::SimFrame f = sim::simulate_frame(app::load_sim_profile(p), 1, 0);
        SweepSource s;
        s.name = "simulated " + fs::path(p).stem().string();
        const int64_t n = f.points.size();
        s.points.reserve(size_t(n) * 4);
        for (int64_t i = 0; i < n; ++i) {
            const float* q = f.points.point(i);
            s.points.insert(s.points.end(), {q[0], q[1], q[2], f.points.dim > 3 ? q[3] : 0.f});
        }
        out.push_back(std::move(s));
    }
    return out;
}

}  // namespace lsf::bench
