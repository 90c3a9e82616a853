// `lsf detect`: one point cloud through a trained detector, no dataset (OpenPCDet
// tools/demo.py; docs/training.md). The config comes from the checkpoint (det::load_detector).
// The cloud goes through the test-time pipeline (frame_from_cloud; the camera-FOV crop first
// when the config has FOV_POINTS_ONLY), one line per detection is printed (LiDAR frame), --out
// writes a KITTI result file (with --calib, else the nominal KITTI calibration) and --render a
// BEV picture. Points outside DATA_CONFIG.POINT_VALUE_LIMITS are refused (or clipped / dropped, as
// configured), a singular --calib is an error, and a detection with a NaN / Inf is never printed.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "apps/cli.h"
#include "apps/trainer.h"
#include "detectors/datasets/dataset.h"
#include "detectors/datasets/kitti/cross_domain.h"
#include "detectors/datasets/kitti/kitti_results.h"
#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/point_cloud.h"
#include "lib/io/point_limits.h"
#include "lib/io/run_folder.h"

using namespace lsf;

namespace {

const char* kDetectUsage =
    "usage: lsf detect --ckpt CKPT --points FILE [--format auto|kitti|nuscenes|pcd|ply]\n"
    "                  [--calib CALIB.txt] [--image-size 1242,375] [--out RESULT.txt] [--render OUT.png]\n"
    "                  [--render-score 0.3] [--cfg CFG] [--set K=V ...] [--threads N] [--precision f32|bf16|int8]\n"
    "                  [--calib-data ROOT [--calib-split S] [--calib-frames 8] [--save-calib FILE] | --calib-file FILE]\n"
    "  Prints: class x y z dx dy dz heading score (LiDAR frame, metres / radians). --out: a KITTI\n"
    "  result file (camera frame; --calib, else a nominal KITTI calibration; 2-D boxes clipped to\n"
    "  --image-size, default KITTI's 1242,375). The config comes from the checkpoint unless --cfg.\n"
    "  The config's FOV_POINTS_ONLY crops the cloud and its TEST.BOX_FILTER.FOV_FILTER drops the boxes\n"
    "  whose centre is outside the image, both with --calib and --image-size, as `lsf test`.\n"
    "  --precision bf16: the BEV backbone and dense head in bf16 with f32 accumulation (needs a CPU\n"
    "  with AVX512_BF16; docs/performance.md).\n"
    "  --precision int8: the BEV backbone quantised (needs AVX512_VNNI), calibrated on --calib-data ROOT\n"
    "  (--calib-split, default the config's test split; --calib-frames 8) or read from --calib-file\n"
    "  (`lsf test --save-calib`), else on the input cloud itself.\n";

std::array<int, 2> parse_image_size(const std::string& s) {
    int w = 0, h = 0;
    char end = 0;
    LSF_CHECK(std::sscanf(s.c_str(), "%d,%d%c", &w, &h, &end) == 2 && w > 0 && h > 0,
              "detect: --image-size wants W,H in pixels (got '%s')", s.c_str());
    return {w, h};
}

// Points projecting into the image (KittiDataset's FOV_POINTS_ONLY crop on a bare cloud).
PointCloud fov_crop(const PointCloud& pc, const Calib& calib, std::array<int, 2> wh) {
    PointCloud out;
    out.dim = pc.dim;
    for (int64_t k = 0; k < pc.size(); ++k) {
        const float* p = pc.point(k);
        const Vec3 uvd = rect_to_image(lidar_to_rect({p[0], p[1], p[2]}, calib), calib);
        if (!(uvd[0] >= 0 && uvd[0] < wh[0] && uvd[1] >= 0 && uvd[1] < wh[1] && uvd[2] >= 0)) continue;
        out.data.insert(out.data.end(), p, p + pc.dim);
        if (pc.has_ring()) out.ring.push_back(pc.ring[size_t(k)]);
    }
    return out;
}

// A detection with a NaN / Inf number is never printed or written: the model or its input is broken.
void check_finite_detections(const det::Detections& d, const std::string& points, const std::string& ckpt) {
    size_t bad = 0, first = 0;
    for (size_t i = 0; i < d.boxes.size(); ++i) {
        const Box3D& x = d.boxes[i];
        const double v[8] = {x.x, x.y, x.z, x.l, x.w, x.h, x.yaw, d.scores[i]};
        if (!std::all_of(v, v + 8, [](double e) { return std::isfinite(e); }) && bad++ == 0) first = i;
    }
    LSF_CHECK(bad == 0, "detect: %s: %zu of %zu detections hold non-finite numbers (first: detection %zu); nothing "
              "printed or written: the model of %s is broken for this input", points.c_str(), bad, d.boxes.size(),
              first, ckpt.c_str());
}

int run_detect(int argc, char** argv) {
    app::Args a(argc, argv,
                {"--ckpt", "--points", "--format", "--calib", "--image-size", "--out", "--render", "--render-score",
                 "--cfg", "--cfg_file", "--set", "--threads", "--precision", "--calib-data", "--calib-split",
                 "--calib-frames", "--calib-file", "--save-calib"},
                {"--help"});
    if (a.has("--help")) {
        std::fputs(kDetectUsage, stdout);
        return 0;
    }
    LSF_CHECK(a.positional().empty(), "detect: unexpected argument '%s'", a.positional()[0].c_str());
    app::set_threads(a);
    const nn::Precision precision = app::precision_option(a);
    const std::string cfg_path = a.str(a.one_of({"--cfg", "--cfg_file"}), "");
    for (const char* o : {"--out", "--render"})  // by file identity, not path text
        for (const char* i : {"--ckpt", "--points", "--calib", "--cfg", "--cfg_file"})
            if (a.has(o) && a.has(i)) check_not_same(a.str(o), a.str(i), strprintf("detect: %s", o));
    det::LoadedDetector m = det::load_detector(a.str("--ckpt"), cfg_path, a.all("--set"));
    const bool calib_given = a.has("--calib-data") || a.has("--calib-file");
    if (precision != nn::Precision::int8) m.det->set_inference_precision(precision);
    else if (calib_given)
        app::int8_from_options(a, *m.det, m.cfg, a.str("--calib-data", ""), m.cfg.data_config.data_split.test, stderr);
    const std::string points = a.str("--points");
    PointCloud pc = read_point_cloud(points, point_format_from_name(a.str("--format", "auto")));
    enforce_point_limits(pc, det::point_limits(m.cfg), det::out_of_limits_policy(m.cfg), points);
    const Calib calib = a.has("--calib") ? read_kitti_calib(a.str("--calib")) : app::nominal_calib();
    const std::array<int, 2> wh = parse_image_size(a.str("--image-size", "1242,375"));
    if (m.cfg.data_config.fov_points_only) {
        const int64_t before = pc.size();
        pc = fov_crop(pc, calib, wh);
        std::fprintf(stderr, "lsf detect: FOV_POINTS_ONLY: %lld of %lld points project into the %dx%d image%s\n",
                     (long long)pc.size(), (long long)before, wh[0], wh[1],
                     a.has("--calib") ? "" : " (nominal KITTI calibration)");
    }
    det::Batch b;
    b.frames.push_back(det::frame_from_cloud(m.cfg, pc));
    if (b.frames[0].voxels.num_voxels == 0)
        std::fprintf(stderr, "warning: %s: no point inside POINT_CLOUD_RANGE; the detections come from the "
                     "network's biases alone\n", points.c_str());
    if (precision == nn::Precision::int8 && !calib_given) {  // calibrated on its own input
        std::fprintf(stderr, "lsf detect: int8 calibration on the input cloud itself (no --calib-data)\n");
        app::calibrate_int8(*m.det, {&b}, points, stderr);
    }
    det::Detections d = m.det->predict(b).at(0);
    check_finite_detections(d, points, a.str("--ckpt"));
    const det::Detections net = d;  // the network's frame, drawn over its (shifted) input points
    // SHIFT_COOR undone; with TEST.BOX_FILTER.FOV_FILTER only the boxes whose centre projects into
    // the image (as `lsf test`)
    det::to_dataset_frame(m.cfg.data_config, calib, wh[0], wh[1], &d);

    for (size_t i = 0; i < d.boxes.size(); ++i) {
        const Box3D& x = d.boxes[i];
        LSF_CHECK(d.labels[i] >= 1 && d.labels[i] <= int(m.cfg.class_names.size()), "detection label %d outside "
                  "CLASS_NAMES", d.labels[i]);
        std::printf("%s %.3f %.3f %.3f %.3f %.3f %.3f %.4f %.4f\n", m.cfg.class_names[size_t(d.labels[i] - 1)].c_str(),
                    x.x, x.y, x.z, x.l, x.w, x.h, x.yaw, d.scores[i]);
    }
    if (a.has("--out"))
        write_kitti_result(a.str("--out"), det::to_kitti_objects(d, m.cfg.class_names, calib, wh[0], wh[1]));
    if (a.has("--render"))
        app::render_frame_png(a.str("--render"), m.cfg, b.frames[0], net, a.number("--render-score", 0.3, 0, 1));
    std::fprintf(stderr, "lsf detect: %s: %zu detections (%lld points)%s%s\n", points.c_str(), d.boxes.size(),
                 (long long)pc.size(), a.has("--out") ? ", result file " : "", a.str("--out", "").c_str());
    return 0;
}

}  // namespace

LSF_COMMAND("detect", "detect objects in one point cloud with a trained detector (tools/demo.py)", run_detect);
