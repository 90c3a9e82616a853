// `lsf check ROOT`: validate a KITTI-format dataset (lib/io/kitti_check.h) and print every
// problem as "error: FILE: line N: ..." / "warning: ...", then a summary; point values outside the
// plausible limits (lib/io/point_limits.h) and singular calibrations are errors. Exit 0 = valid,
// 1 = errors found (warnings alone do not fail unless --strict).
#include <cstdint>
#include <cstdio>

#include "apps/cli.h"
#include "lib/core/check.h"
#include "lib/io/kitti_check.h"

namespace {

const char* kUsage =
    "usage: lsf check ROOT [--split NAME] [--subset training|testing] [--velodyne-dir DIR]\n"
    "                 [--dim N] [--no-box-points] [--strict] [--max-print N]\n"
    "                 [--max-abs-xyz 1000] [--intensity-range 0,1e6]\n"
    "  Validates ROOT/<subset>/{velodyne,label_2,calib}/ (and ring/ when present) for the frames of\n"
    "  ImageSets/<split>.txt (default: every frame of the velodyne folder, and every split file).\n"
    "  --dim N          floats per point (default 4)\n"
    "  --no-box-points  skip the 'box contains no LiDAR points' warnings\n"
    "  --strict         warnings also make the exit code non-zero\n"
    "  --max-print N    print at most N issues (default 200; the summary counts all)\n"
    "  --max-abs-xyz M, --intensity-range LO,HI  plausible point values (column 3 = intensity);\n"
    "                   points outside are errors, as the training loaders' default\n";

int run_check(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--split", "--subset", "--velodyne-dir", "--dim", "--max-print", "--max-abs-xyz",
                      "--intensity-range"},
                     {"--no-box-points", "--strict", "--help"});
    if (a.has("--help")) return std::printf("%s", kUsage), 0;
    LSF_CHECK(a.positional().size() == 1, "check: expected one dataset root\n%s", kUsage);
    lsf::KittiCheckOptions o;
    o.split = a.str("--split", "");
    o.subset = a.str("--subset", "training");
    o.velodyne_dir = a.str("--velodyne-dir", "velodyne");
    o.num_point_features = int(a.integer("--dim", 4, 3, 64));
    o.check_box_points = !a.has("--no-box-points");
    const long long max_print = a.integer("--max-print", 200, 0, INT64_MAX);
    o.point_limits.max_abs_xyz = a.number("--max-abs-xyz", o.point_limits.max_abs_xyz, 1e-9, 1e30);
    if (a.has("--intensity-range")) {
        double lo = 0, hi = 0;
        char end = 0;
        LSF_CHECK(std::sscanf(a.str("--intensity-range").c_str(), "%lf,%lf%c", &lo, &hi, &end) == 2,
                  "check: --intensity-range wants LO,HI (got '%s')", a.str("--intensity-range").c_str());
        o.point_limits.intensity_min = lo;
        o.point_limits.intensity_max = hi;
    }
    if (o.num_point_features < 4) o.point_limits.intensity_column = -1;
    lsf::validate_point_limits(o.point_limits, "check");
    lsf::app::Progress bar("check", 0);
    o.progress = [&](int64_t done, int64_t total) {
        if (done == 1) bar = lsf::app::Progress("check", total);
        bar.update(done);
    };
    const std::string& root = a.positional()[0];
    lsf::KittiCheckReport r = lsf::check_kitti_dataset(root, o);
    if (r.frames > 0) bar.finish();
    long long printed = 0;
    for (const lsf::CheckIssue& i : r.issues)
        if (printed++ < max_print) std::printf("%s\n", i.str().c_str());
    if (printed > max_print) std::printf("... %lld more issues not printed\n", printed - max_print);
    std::printf("%s: %lld frames, %lld points, objects:", root.c_str(), (long long)r.frames, (long long)r.points);
    for (const auto& [cls, n] : r.objects) std::printf(" %s %lld", cls.c_str(), (long long)n);
    std::printf("%s\n", r.objects.empty() ? " none" : "");
    bool fail = !r.ok() || (a.has("--strict") && r.warnings > 0);
    std::printf("%s: %lld errors, %lld warnings -> %s\n", root.c_str(), (long long)r.errors, (long long)r.warnings,
                fail ? "INVALID" : "OK");
    return fail ? 1 : 0;
}

}  // namespace

LSF_COMMAND("check", "validate a KITTI-format dataset (points, labels, calib, splits)", run_check);
