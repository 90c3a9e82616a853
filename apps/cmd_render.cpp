// `lsf render`: a bird's-eye-view PNG of one point cloud with optional ground-truth labels and
// detections (KITTI label / result files, converted to LiDAR boxes with the frame's calib).
// Drawing lives in apps/render_bev.h so `lsf test --render` and the main job reuse it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "apps/cli.h"
#include "apps/render_bev.h"
#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/run_folder.h"

namespace {

const char* kUsage =
    "usage: lsf render --points F [--format auto|kitti|nuscenes|bin|pcd|ply] [--dim N]\n"
    "                  [--labels F] [--results F ...] [--calib F] [--range x0,y0,x1,y1 | x0,y0,z0,x1,y1,z1]\n"
    "                  [--resolution M] [--shade height|intensity] [--intensity-max V]\n"
    "                  [--min-score S] [--grid M] --out bev.png|bev.ppm\n"
    "  Ground truth (--labels, KITTI label_2) is drawn green, detections (--results, KITTI result\n"
    "  files with scores) red with their score; both need --calib. Image up = LiDAR +x, left = +y.\n"
    "  --results given k times: k panels side by side (same points and ground truth), one per file in\n"
    "  the order given, 8 px apart (e.g. two models on one frame).\n"
    "  --range      metres; default 0,-40,-3,70.4,40,1 (OpenPCDet KITTI); z sets the height colours\n"
    "  --resolution metres per pixel (default 0.1)\n";

std::vector<double> parse_list(const std::string& s) {
    std::vector<double> v;
    std::stringstream ss(s);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
        double d;
        LSF_CHECK(lsf::parse_double(tok, &d) && std::isfinite(d), "render: bad number '%s' in '%s'", tok.c_str(),
                  s.c_str());
        v.push_back(d);
    }
    return v;
}

std::vector<lsf::Box3D> lidar_boxes(const std::vector<lsf::KittiObject>& objs, const lsf::Calib& calib,
                                    std::vector<double>* scores) {
    std::vector<lsf::Box3D> out;
    for (const lsf::KittiObject& o : objs) {
        if (o.type == "DontCare") continue;
        out.push_back(lsf::camera_to_lidar(o.box, calib));
        if (scores) scores->push_back(o.score);
    }
    return out;
}

int run_render(int argc, char** argv) {
    lsf::app::Args a(argc, argv,
                     {"--points", "--format", "--dim", "--labels", "--results", "--calib", "--range", "--resolution",
                      "--shade", "--intensity-max", "--min-score", "--grid", "--out"},
                     {"--help"});
    if (a.has("--help")) return std::printf("%s", kUsage), 0;
    LSF_CHECK(a.positional().empty(), "render: unexpected argument '%s'\n%s", a.positional()[0].c_str(), kUsage);
    std::string points_path = a.str("--points"), out = a.str("--out");
    for (const char* in : {"--points", "--labels", "--results", "--calib"})  // by file identity
        for (const std::string& f : a.all(in)) lsf::check_not_same(out, f, "render: --out");
    lsf::PointFormat fmt = lsf::point_format_from_name(a.str("--format", "auto"));
    const int dim = int(a.integer("--dim", 0, 3, 64));  // the numeric options before any file is read
    lsf::app::BevOptions o;
    o.resolution = a.positive("--resolution", 0.1, 1000);
    o.min_score = a.number("--min-score", 0.0, 0, 1);
    o.grid_step = a.number("--grid", 10.0, 0, 1e6);
    lsf::PointCloud pc = lsf::read_point_cloud(points_path, fmt, dim);

    if (a.has("--range")) {
        std::vector<double> r = parse_list(a.str("--range"));
        LSF_CHECK(r.size() == 4 || r.size() == 6, "render: --range needs 4 or 6 numbers, got %zu", r.size());
        if (r.size() == 4) o.x_min = r[0], o.y_min = r[1], o.x_max = r[2], o.y_max = r[3];
        else o.x_min = r[0], o.y_min = r[1], o.z_min = r[2], o.x_max = r[3], o.y_max = r[4], o.z_max = r[5];
        LSF_CHECK(o.x_max > o.x_min && o.y_max > o.y_min && o.z_max > o.z_min, "render: empty --range");
    }
    std::string shade = a.str("--shade", "height");
    LSF_CHECK(shade == "height" || shade == "intensity", "render: --shade is height or intensity");
    o.shade = shade == "height" ? lsf::app::BevShade::Height : lsf::app::BevShade::Intensity;
    bool nuscenes = (fmt == lsf::PointFormat::Auto ? lsf::point_format_for_path(points_path) : fmt) ==
                    lsf::PointFormat::NuscenesBin;
    o.intensity_max = a.positive("--intensity-max", nuscenes ? 255.0 : 1.0, 1e30);

    std::vector<lsf::Box3D> gt;
    const std::vector<std::string> results = a.all("--results");
    std::vector<std::vector<lsf::Box3D>> det(std::max<size_t>(results.size(), 1));
    std::vector<std::vector<double>> scores(det.size());
    if (a.has("--labels") || !results.empty()) {
        LSF_CHECK(a.has("--calib"), "render: --labels / --results need --calib (camera -> LiDAR boxes)");
        lsf::Calib calib = lsf::read_kitti_calib(a.str("--calib"));
        if (a.has("--labels")) gt = lidar_boxes(lsf::read_kitti_label(a.str("--labels")), calib, nullptr);
        for (size_t k = 0; k < results.size(); ++k)
            det[k] = lidar_boxes(lsf::read_kitti_result(results[k]), calib, &scores[k]);
    }
    std::vector<lsf::app::BevImage> panels;
    size_t boxes = 0;
    for (size_t k = 0; k < det.size(); ++k) {
        panels.push_back(lsf::app::render_bev(pc, gt, det[k], scores[k], o));
        boxes += det[k].size();
    }
    const lsf::app::BevImage img = lsf::app::side_by_side(panels, 8, o.background);
    lsf::app::write_image_atomic(out, img);
    std::printf("%s: %d x %d pixels, %lld points, %zu ground-truth boxes, %zu detections in %zu panel(s)\n",
                out.c_str(), img.width, img.height, (long long)pc.size(), gt.size(), boxes, panels.size());
    return 0;
}

}  // namespace

LSF_COMMAND("render", "bird's-eye-view PNG of points, labels and detections", run_render);
