// `lsf simulate`: writes a KITTI-format dataset of simulated street scenes seen by one LiDAR
// profile (docs/simulator.md): training/{velodyne,ring,label_2,calib,image_2}, ImageSets/{train,val}
// and ROOT/profile.yaml (the exact profile and seed). Frames 0..N-1 are train, N..N+M-1 val.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
#include "apps/sensor_profile_yaml.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/run_folder.h"
#include "lib/sim/simulator.h"

namespace fs = std::filesystem;

// A path, or the name of a shipped profile (data/sensors/NAME.yaml).
static std::string resolve_profile(const std::string& p) {
    if (fs::is_regular_file(p)) return p;
    for (std::string dir : {std::string(LSF_SOURCE_DIR) + "/data/sensors/", std::string("data/sensors/")}) {
        if (fs::is_regular_file(dir + p + ".yaml")) return dir + p + ".yaml";
        if (fs::is_regular_file(dir + p)) return dir + p;
    }
    LSF_FAIL("simulate: profile '%s' not found (a YAML path, or waymo-like / kitti-like / nuscenes-like)", p.c_str());
}

static int run_simulate(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--profile", "--frames", "--val-frames", "--seed", "--out", "--threads"}, {"--help"});
    if (a.has("--help")) {
        std::printf(
            "usage: lsf simulate --profile PROFILE.yaml|NAME --frames N [--val-frames M] --seed S --out ROOT "
            "[--threads T]\n  writes ROOT/training/{velodyne,ring,label_2,calib}, ROOT/ImageSets/{train,val}.txt,"
            " ROOT/profile.yaml\n  shipped profiles: data/sensors/{waymo,kitti,nuscenes}-like.yaml\n");
        return 0;
    }
    lsf::app::set_threads(a);
    std::string path = resolve_profile(a.str("--profile"));
    lsf::sim::SimProfile prof = lsf::app::load_sim_profile(path);
    long long n_train = a.integer("--frames", 0, 1000000), n_val = a.integer("--val-frames", 0, 0, 1000000);
    long long seed = a.integer("--seed", 0, INT64_MAX);
    LSF_CHECK(n_train + n_val > 0 && n_train + n_val <= 1000000,
              "simulate: need 0 < frames + val-frames <= 1000000, got %lld + %lld", n_train, n_val);
    std::string root = a.str("--out");
    lsf::check_not_same(root + "/profile.yaml", path, "simulate: --out");  // by file identity
    for (const char* d :
         {"training/velodyne", "training/ring", "training/label_2", "training/calib", "training/image_2", "ImageSets"})
        fs::create_directories(root + "/" + d);

    // Frames are independent: simulate and write them in parallel (each frame single-threaded
    // inside; a batch of one frame parallelises over its beams instead), in batches so the
    // progress bar moves. The files do not depend on the schedule.
    int64_t total = n_train + n_val, points = 0, labels = 0;
    std::vector<std::string> train_ids, val_ids;
    for (int64_t i = 0; i < total; ++i) (i < n_train ? train_ids : val_ids).push_back(lsf::kitti_frame_id(i));
    lsf::app::Progress bar("simulate", total);
    auto t0 = std::chrono::steady_clock::now();
    const int64_t batch = 16;
    for (int64_t b0 = 0; b0 < total; b0 += batch) {
        int64_t b1 = std::min(total, b0 + batch);
        std::vector<int64_t> pts(size_t(b1 - b0), 0), objs(size_t(b1 - b0), 0);
        std::vector<std::string> errors(size_t(b1 - b0));
#pragma omp parallel for schedule(dynamic, 1) if (b1 - b0 > 1)
        for (int64_t i = b0; i < b1; ++i) {
            try {
                lsf::sim::SimFrame f = lsf::sim::simulate_frame(prof, uint64_t(seed), i);
                lsf::sim::write_sim_frame(root, lsf::kitti_frame_id(i), f);
                pts[size_t(i - b0)] = f.points.size();
                objs[size_t(i - b0)] = int64_t(f.labels.size());
            } catch (const std::exception& e) {
                errors[size_t(i - b0)] = e.what();
            }
        }
        for (size_t k = 0; k < errors.size(); ++k) {
            LSF_CHECK(errors[k].empty(), "simulate: frame %lld: %s", (long long)(b0 + int64_t(k)), errors[k].c_str());
            points += pts[k];
            labels += objs[k];
        }
        bar.update(b1, lsf::strprintf("%lld pts/frame", (long long)(points / b1)));
    }
    bar.finish();
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    lsf::write_image_set(root + "/ImageSets/train.txt", train_ids);
    lsf::write_image_set(root + "/ImageSets/val.txt", val_ids);
    lsf::write_file_atomic(root + "/profile.yaml", lsf::app::sim_profile_to_yaml(prof, uint64_t(seed), n_train, n_val));
    std::printf(
        "simulate: %s -> %s: %lld train + %lld val frames, %.0f points and %.1f labelled objects per frame, "
        "%.2f frames/s\n",
        prof.sensor.name.c_str(), root.c_str(), n_train, n_val, double(points) / double(total),
        double(labels) / double(total), double(total) / secs);
    return 0;
}

LSF_COMMAND("simulate", "write a simulated multi-sensor KITTI-format dataset", run_simulate);
