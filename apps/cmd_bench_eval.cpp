// `lsf bench eval`: time the KITTI evaluation (lib/eval/kitti_eval.h) on generated label frames
// and simulated detector results (lib/eval/synthetic.h); prints min / median over repeats.
// Default: 3,769 frames (the KITTI val split), classes Car, Pedestrian, Cyclist.
// `lsf bench geometry` times the geometry kernels the detectors use (NMS, IoU matrix, points in boxes).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>

#include "apps/cli.h"
#include "lib/core/check.h"
#include "lib/eval/kitti_eval.h"
#include "lib/eval/synthetic.h"
#include "lib/geometry/iou.h"
#include "lib/geometry/nms.h"
#include "lib/geometry/transforms.h"
#include "lib/io/kitti.h"

using namespace lsf;
using namespace lsf::eval;

static int run_bench_eval(int argc, char** argv) {
    app::Args a(argc, argv, {"--frames", "--reps", "--threads", "--seed", "--fp-per-frame", "--write"},
                {"--help"});
    if (a.has("--help")) {
        std::printf("usage: lsf bench eval [--frames 3769] [--reps 5] [--threads T] [--seed 0] "
                    "[--fp-per-frame 3] [--write DIR]\n"
                    "  --write DIR also saves the generated set as DIR/label_2, DIR/results and\n"
                    "  DIR/frames.txt (KITTI text files) for `lsf eval` or another evaluator\n");
        return 0;
    }
    app::set_threads(a);
    const long long nf = a.integer("--frames", 3769, 1, 10000000), reps = a.integer("--reps", 5, 1, 1000000);
    const uint64_t seed = static_cast<uint64_t>(a.integer("--seed", 0, 0, INT64_MAX));
    JitterParams p;
    p.fp_per_frame = a.number("--fp-per-frame", 3.0, 0.0, 1000.0);
    std::vector<std::vector<KittiObject>> gt(nf), det(nf);
    size_t ngt = 0, ndet = 0;
    for (long long f = 0; f < nf; ++f) {
        gt[f] = random_label_frame(seed, f);
        det[f] = jitter_detections(gt[f], p, seed, f);
        ngt += gt[f].size();
        ndet += det[f].size();
    }
    if (a.has("--write")) {
        const std::string dir = a.str("--write");
        std::filesystem::create_directories(dir + "/label_2");
        std::filesystem::create_directories(dir + "/results");
        std::vector<std::string> ids;
        for (long long f = 0; f < nf; ++f) {
            ids.push_back(kitti_frame_id(f));
            write_kitti_label(dir + "/label_2/" + ids.back() + ".txt", gt[f], 2);
            write_kitti_result(dir + "/results/" + ids.back() + ".txt", det[f], 4);
        }
        write_image_set(dir + "/frames.txt", ids);
        std::printf("wrote %s/{label_2,results,frames.txt}\n", dir.c_str());
    }
    std::printf("bench eval: %lld frames, %zu labels, %zu detections; classes Car,Pedestrian,Cyclist\n",
                nf, ngt, ndet);
    EvalOptions opt;
    std::vector<double> times;
    EvalResult r;
    for (long long k = 0; k < reps; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        r = evaluate_kitti(gt, det, opt);
        times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(times.begin(), times.end());
    std::printf("evaluate_kitti: min %.3f s  median %.3f s  (%lld reps)\n", times.front(),
                times[times.size() / 2], reps);
    std::printf("Car 3d AP_R40 moderate = %.4f (sanity)\n", ap_r40(r.classes[0].precision[0][k3d][1]));
    return 0;
}

LSF_COMMAND("bench eval", "KITTI evaluation speed on generated results (min/median)", run_bench_eval);

// min and median seconds of fn over reps runs.
template <typename F>
static std::pair<double, double> time_it(long long reps, F fn) {
    std::vector<double> t;
    for (long long k = 0; k < reps; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        fn();
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(t.begin(), t.end());
    return {t.front(), t[t.size() / 2]};
}

static int run_bench_geometry(int argc, char** argv) {
    app::Args a(argc, argv, {"--reps", "--threads", "--seed"}, {"--help"});
    if (a.has("--help")) {
        std::printf("usage: lsf bench geometry [--reps 10] [--threads T] [--seed 0]\n");
        return 0;
    }
    app::set_threads(a);
    const long long reps = a.integer("--reps", 10, 1, 1000000);
    std::mt19937 rng(static_cast<uint32_t>(a.integer("--seed", 0, 0, UINT32_MAX)));
    std::uniform_real_distribution<double> u(0, 1);
    // 4096 car-sized boxes in the KITTI range (the pre-NMS top-k of docs/detectors.md).
    std::vector<Box3D> boxes;
    std::vector<double> scores;
    for (int i = 0; i < 4096; ++i) {
        boxes.push_back({70.4 * u(rng), 80 * u(rng) - 40, -1, 3.9, 1.6, 1.56, 6.28 * u(rng)});
        scores.push_back(u(rng));
    }
    NmsConfig cfg;
    cfg.iou_thresh = 0.01;
    cfg.post_max = 500;
    size_t kept = 0;
    auto t = time_it(reps, [&] { kept = nms_bev(boxes, scores, cfg).size(); });
    std::printf("nms_bev, 4096 boxes, thr 0.01, keep <= 500 (%zu kept): min %.2f ms  median %.2f ms\n",
                kept, t.first * 1e3, t.second * 1e3);
    const std::vector<Box3D> a500(boxes.begin(), boxes.begin() + 500);
    double sink = 0;
    t = time_it(reps, [&] { sink += iou_matrix(a500, a500, IouKind::k3d)[1]; });
    std::printf("iou_matrix 3d, 500 x 500:                          min %.2f ms  median %.2f ms\n",
                t.first * 1e3, t.second * 1e3);
    std::vector<float> pts(120000 * 4);
    for (size_t i = 0; i < pts.size(); ++i)  // x, y in [-40, 40], z in [-2, 1]
        pts[i] = static_cast<float>(i % 4 == 2 ? 3 * u(rng) - 2 : 80 * u(rng) - 40);
    const std::vector<Box3D> gt(boxes.begin(), boxes.begin() + 20);
    t = time_it(reps, [&] { sink += points_in_boxes(pts.data(), 120000, 4, gt)[0]; });
    std::printf("points_in_boxes, 120k points x 20 boxes:           min %.2f ms  median %.2f ms\n",
                t.first * 1e3, t.second * 1e3);
    volatile double keep_alive = sink;  // the timed results must not be optimised away
    (void)keep_alive;
    return 0;
}

LSF_COMMAND("bench geometry", "rotated NMS / IoU matrix / points-in-boxes speed (min/median)",
            run_bench_geometry);
