// `lsf bench point`: PV-RCNN's point ops (lib/point, docs/point.md) on real and stress-size clouds:
// farthest point sampling of 2048 keypoints from the real KITTI frame (whole frame and cropped to
// the KITTI point-cloud range, as VoxelSetAbstraction sees it), 4096 keypoints from a 150k-point
// synthetic 64-beam scan, from a waymo-like frame simulated in process (data/sensors/waymo-like.yaml,
// seed 1, azimuth steps raised until the frame has >= 150,000 points) and from a frame given with
// --stress, and ball queries from those keypoints at VoxelSetAbstraction's radii. One warm-up, then
// median and range (min..max) over --repeats runs; the plain references once for comparison; the
// load average before and after; --json writes the figures as the other benches do.
//   lsf bench point [--kitti FILE.bin] [--stress FILE.bin] [--repeats 5] [--threads N] [--json FILE]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <fstream>

#include "apps/bench/bench_util.h"
#include "apps/bench/scaling.h"
#include "apps/cli.h"
#include "apps/sensor_profile_yaml.h"
#include "lib/core/check.h"
#include "lib/core/clock.h"
#include "lib/core/rng.h"
#include "lib/io/kitti.h"
#include "lib/point/ball_query.h"
#include "lib/point/fps.h"
#include "lib/sim/simulator.h"

namespace {

using namespace lsf;

double seconds_of(const std::function<void()>& f) {
    const double t0 = now_s();
    f();
    return now_s() - t0;
}

// Median (the upper one for an even count) and range over `repeats` runs after one warm-up; printed
// and added to the report as KEY_median_ms / _min_ms / _max_ms.
void timed(const std::string& what, const std::string& key, int repeats, bench::Report* rep,
           const std::function<void()>& f) {
    f();
    std::vector<double> t;
    for (int r = 0; r < repeats; ++r) t.push_back(seconds_of(f));
    const bench::Spread s = bench::spread_of(t);
    std::printf("  %-58s median %9.2f ms  range %8.2f .. %8.2f ms\n", what.c_str(), s.median * 1e3, s.min * 1e3,
                s.max * 1e3);
    rep->kv(key + "_median_ms", s.median * 1e3), rep->kv(key + "_min_ms", s.min * 1e3);
    rep->kv(key + "_max_ms", s.max * 1e3);
}

std::string load_average() {  // /proc/loadavg's first three fields
    std::ifstream f("/proc/loadavg");
    std::string a, b, c;
    f >> a >> b >> c;
    return a + " " + b + " " + c;
}

// xyz (N, 3) of a point cloud, optionally only the points inside [lo, hi) per axis.
Tensor xyz_of(const PointCloud& pc, const float* lo = nullptr, const float* hi = nullptr) {
    std::vector<float> v;
    for (int64_t i = 0; i < pc.size(); ++i) {
        const float* p = pc.point(i);
        bool in = true;
        for (int a = 0; lo && a < 3; ++a) in = in && p[a] >= lo[a] && p[a] < hi[a];
        if (in) v.insert(v.end(), p, p + 3);
    }
    return Tensor::from_vector<float>(v, {int64_t(v.size() / 3), 3});
}

// A synthetic 64-beam spinning scan of about n points: a ground plane out to 75 m and boxes.
Tensor synthetic_scan(int64_t n) {
    Rng rng(1);
    std::vector<float> v;
    const int beams = 64;
    const int64_t per_beam = n / beams;
    for (int b = 0; b < beams; ++b) {
        const double elev = -0.30 + 0.33 * b / (beams - 1);  // rad
        for (int64_t i = 0; i < per_beam; ++i) {
            const double az = 2 * M_PI * double(i) / double(per_beam);
            double r = elev < -0.01 ? 2.0 / std::tan(-elev) : 75.0;
            r = std::min(r, 75.0) * (1 + 0.01 * rng.normal());
            if (rng.uniform() < 0.2) r = std::min(r, rng.uniform(5, 40));  // an object in front
            v.push_back(float(r * std::cos(az) * std::cos(elev)));
            v.push_back(float(r * std::sin(az) * std::cos(elev)));
            v.push_back(float(2.0 + r * std::sin(elev)));
        }
    }
    return Tensor::from_vector<float>(v, {int64_t(v.size() / 3), 3});
}

Tensor gather_rows(const Tensor& xyz, const Tensor& idx) {
    const int64_t M = idx.numel();
    Tensor out = Tensor::empty({M, 3}, DType::f32);
    for (int64_t m = 0; m < M; ++m)
        for (int a = 0; a < 3; ++a) out.data<float>()[m * 3 + a] = xyz.data<float>()[idx.data<int64_t>()[m] * 3 + a];
    return out;
}

// A waymo-like frame simulated in process: data/sensors/waymo-like.yaml, seed 1, frame 0, with the
// azimuth steps per turn raised (at most 3 tries) until it has at least `min_points` points.
Tensor waymo_like_frame(int64_t min_points, std::string* what) {
    sim::SimProfile p = app::load_sim_profile(std::string(LSF_SOURCE_DIR) + "/data/sensors/waymo-like.yaml");
    PointCloud pc;
    for (int attempt = 0; attempt < 3; ++attempt) {
        pc = sim::simulate_frame(p, 1, 0).points;
        if (pc.size() >= min_points) break;
        p.sensor.points_per_beam = int(std::ceil(p.sensor.points_per_beam * 1.02 * double(min_points) / double(pc.size())));
    }
    *what = strprintf("waymo-like simulated frame (seed 1, %d azimuth steps per beam)", p.sensor.points_per_beam);
    return xyz_of(pc);
}

void bench_cloud(const std::string& name, const std::string& key, const Tensor& xyz, int64_t keypoints, int repeats,
                 bool with_reference, bench::Report* rep) {
    const int64_t n = xyz.size(0);
    std::printf("\n%s: %lld points, %lld keypoints\n", name.c_str(), (long long)n, (long long)keypoints);
    rep->kv(key + "/points", double(n)), rep->kv(key + "/keypoints", double(keypoints));
    Tensor kp_idx;
    timed("farthest_point_sample (fast)", key + "/fps", repeats, rep,
          [&] { kp_idx = point::farthest_point_sample(xyz, {n}, keypoints); });
    if (with_reference) {
        Tensor ref;
        const double t = seconds_of([&] { ref = point::farthest_point_sample_reference(xyz, {n}, keypoints); });
        std::printf("  %-58s once   %9.2f ms  (identical: %s)\n", "farthest_point_sample_reference (plain loops)", t * 1e3,
                    ref.to_vector<int64_t>() == kp_idx.to_vector<int64_t>() ? "yes" : "NO");
        rep->kv(key + "/fps_reference_ms", t * 1e3);
    }
    const Tensor kp = gather_rows(xyz, kp_idx);
    const int64_t M = kp.size(0);
    struct Q { float r; int64_t ns; };
    for (Q q : {Q{0.4f, 16}, Q{0.8f, 16}, Q{2.4f, 32}, Q{4.8f, 32}}) {
        char what[96];
        std::snprintf(what, sizeof what, "ball_query grid, r %.1f nsample %lld", double(q.r), (long long)q.ns);
        point::BallQueryResult res;
        timed(what, key + strprintf("/ball_query_r%.1f", double(q.r)), repeats, rep,
              [&] { res = point::ball_query(xyz, {n}, kp, {M}, q.r, q.ns); });
        if (with_reference && q.r == 0.8f) {
            point::BallQueryResult ref;
            const double t = seconds_of([&] { ref = point::ball_query_reference(xyz, {n}, kp, {M}, q.r, q.ns); });
            std::printf("  %-58s once   %9.2f ms  (identical: %s)\n", "ball_query_reference (brute force), r 0.8", t * 1e3,
                        ref.idx.to_vector<int32_t>() == res.idx.to_vector<int32_t>() ? "yes" : "NO");
        }
    }
}

int run_bench_point(int argc, char** argv) {
    app::Args a(argc, argv, {"--kitti", "--stress", "--repeats", "--threads", "--json"}, {"--help"});
    if (a.has("--help")) {
        std::printf("usage: lsf bench point [--kitti FILE.bin] [--stress FILE.bin] [--repeats N (5)] [--threads N]\n"
                    "                       [--json FILE]\n"
                    "  FPS and ball query (lib/point) on the real KITTI frame, a 150k-point synthetic scan and a\n"
                    "  >= 150k-point waymo-like simulated frame (4096 keypoints)\n");
        return 0;
    }
    const int repeats = int(a.integer("--repeats", 5, 1, 1000000));
    app::set_threads(a);
    int threads = 1;
#ifdef _OPENMP
    threads = omp_get_max_threads();
#endif
    const std::string load0 = load_average();
    std::printf("lsf bench point | threads %d | repeats %d | load average %s\n", threads, repeats, load0.c_str());
    bench::Report rep;
    rep.begin();
    rep.kv("threads", double(threads)), rep.kv("repeats", double(repeats)), rep.kv("load_average_start", load0);
    const std::string kitti =
        a.str("--kitti", std::string(LSF_SOURCE_DIR) + "/../shared/data/real/kitti_openpcdet_pr653/training/velodyne/000000.bin");
    const PointCloud pc = read_kitti_velodyne(kitti);
    const float lo[3] = {0.f, -40.f, -3.f}, hi[3] = {70.4f, 40.f, 1.f};  // KITTI POINT_CLOUD_RANGE
    bench_cloud("KITTI " + kitti + " (whole frame)", "kitti_whole", xyz_of(pc), 2048, repeats, false, &rep);
    bench_cloud("KITTI frame cropped to [0, -40, -3, 70.4, 40, 1]", "kitti_range", xyz_of(pc, lo, hi), 2048, repeats,
                true, &rep);
    if (a.has("--stress")) {
        const std::string s = a.str("--stress");
        bench_cloud("stress " + s, "stress_file", xyz_of(read_kitti_velodyne(s)), 4096, repeats, false, &rep);
    }
    bench_cloud("stress: synthetic 64-beam scan", "synthetic_150k", synthetic_scan(150000), 4096, repeats, false, &rep);
    std::string what;
    const Tensor waymo = waymo_like_frame(150000, &what);
    bench_cloud("stress: " + what, "waymo_like_150k", waymo, 4096, repeats, false, &rep);
    const std::string load1 = load_average();
    std::printf("\nload average at the end %s\n", load1.c_str());
    rep.kv("load_average_end", load1);
    if (a.has("--json")) rep.write(a.str("--json"));
    return 0;
}

}  // namespace

LSF_COMMAND("bench point", "PV-RCNN point ops: farthest point sampling and ball query timings", run_bench_point);
