// `lsf downsample`: beam-based downsampling of a KITTI-format dataset (docs/method.md; the paper's
// 32 / 16 / 32* / 16* copies), and `lsf bench beams`, the in-memory timing of the same library
// call (lib/beams/beams.h). Labels, calib, images and ImageSets are copied unchanged; the output
// carries a ring file with the kept beams renumbered from the top.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

#include "apps/cli.h"
#include "lib/beams/beams.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/kitti_dataset.h"
#include "lib/io/run_folder.h"

namespace fs = std::filesystem;
using lsf::beams::BeamMethod;

static void copy_if_exists(const std::string& from, const std::string& to) {
    if (!fs::exists(from)) return;
    fs::create_directories(fs::path(to).parent_path());
    std::string tmp = to + ".tmp." + std::to_string(::getpid());
    fs::copy_file(from, tmp, fs::copy_options::overwrite_existing);
    fs::rename(tmp, to);
}

static int run_downsample(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--in", "--out", "--beams", "--method", "--velodyne-dir", "--kmeans-beams"},
                     {"--halve", "--help"});
    if (a.has("--help")) {
        std::printf(
            "usage: lsf downsample --in ROOT --beams 32|16 [--halve] [--method auto|ring|scan|kmeans] --out ROOT2\n"
            "       [--velodyne-dir velodyne] [--kmeans-beams 64]\n"
            "  beam labels: ring file if present, else scan order (raw spinning-LiDAR files), else K-means\n"
            "  keeps every 2nd (32) or 4th (16) beam from the top; --halve keeps every 2nd point per beam\n");
        return 0;
    }
    std::string in = a.str("--in"), out = a.str("--out"), vdir = a.str("--velodyne-dir", "velodyne");
    int target = int(a.integer("--beams", 1, 128));
    bool halve = a.has("--halve");
    BeamMethod method = lsf::beams::beam_method_from_name(a.str("--method", "auto"));
    int kmeans_beams = int(a.integer("--kmeans-beams", 64, 1, 1024));
    std::vector<std::string> ids = lsf::list_frame_ids(in + "/training/" + vdir);
    LSF_CHECK(!ids.empty(), "downsample: no frames in %s/training/%s", in.c_str(), vdir.c_str());
    // By file identity (device + inode), not by path text: "d", "./d/" and a symlink are one folder.
    lsf::check_not_same(out, in, "downsample");
    fs::create_directories(out + "/training/velodyne");
    fs::create_directories(out + "/training/ring");
    for (const std::string& sub : {vdir, std::string("velodyne"), std::string("ring"), std::string("label_2"),
                                  std::string("calib"), std::string("image_2")})
        for (const char* to : {"velodyne", "ring", "label_2", "calib", "image_2"})
            lsf::check_not_same(out + "/training/" + to, in + "/training/" + sub, "downsample");
    lsf::check_not_same(out + "/ImageSets", in + "/ImageSets", "downsample");

    int found_min = 1 << 30, found_max = 0, kept_beams = 0;
    int64_t pts_in = 0, pts_out = 0;
    const char* used = "";
    lsf::app::Progress bar("downsample", int64_t(ids.size()));
    for (size_t i = 0; i < ids.size(); ++i) {
        const std::string& id = ids[i];
        std::string vpath = in + "/training/" + vdir + "/" + id + ".bin";
        lsf::PointCloud pc = lsf::read_kitti_velodyne(vpath);
        std::string rpath = in + "/training/ring/" + id + ".bin";
        if (method != BeamMethod::Scan && method != BeamMethod::KMeans && fs::exists(rpath))
            pc.ring = lsf::read_kitti_ring(rpath, pc.size());
        lsf::beams::BeamLabels labels;
        try {
            labels = lsf::beams::label_beams(pc, method, kmeans_beams);
        } catch (const lsf::Error& e) {
            LSF_FAIL("%s: %s", vpath.c_str(), e.what());
        }
        LSF_CHECK(labels.beams % target == 0, "%s: %d beams found (%s), not a multiple of --beams %d", vpath.c_str(),
                  labels.beams, lsf::beams::beam_method_name(labels.method), target);
        lsf::beams::DownsampleStats st;
        lsf::PointCloud ds = lsf::beams::downsample_beams(pc, labels, labels.beams / target, halve ? 2 : 1, &st);
        lsf::write_kitti_velodyne(out + "/training/velodyne/" + id + ".bin", ds);
        lsf::write_kitti_ring(out + "/training/ring/" + id + ".bin", ds.ring);
        for (const char* sub : {"label_2/%s.txt", "calib/%s.txt", "image_2/%s.png"}) {
            std::string rel = lsf::strprintf(sub, id.c_str());
            copy_if_exists(in + "/training/" + rel, out + "/training/" + rel);
        }
        found_min = std::min(found_min, st.beams_found);
        found_max = std::max(found_max, st.beams_found);
        kept_beams = st.beams_kept;
        pts_in += st.points_in;
        pts_out += st.points_kept;
        used = lsf::beams::beam_method_name(labels.method);
        bar.update(int64_t(i) + 1);
    }
    bar.finish();
    for (const char* split : {"train", "val", "trainval", "test"})
        copy_if_exists(in + "/ImageSets/" + split + ".txt", out + "/ImageSets/" + split + ".txt");
    std::printf("downsample: %zu frames, beams found %d%s (%s), beams kept %d%s, points kept %lld of %lld (%.1f %%)\n",
                ids.size(), found_min, found_min != found_max ? lsf::strprintf("..%d", found_max).c_str() : "", used,
                kept_beams, halve ? " (every 2nd point per beam)" : "", (long long)pts_out, (long long)pts_in,
                100.0 * double(pts_out) / double(std::max<int64_t>(pts_in, 1)));
    return 0;
}

static int run_bench_beams(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--in", "--reps"}, {"--help"});
    std::string def =
        std::string(LSF_SOURCE_DIR) + "/../shared/data/real/kitti_openpcdet_pr653/training/velodyne/000000.bin";
    if (a.has("--help")) {
        std::printf(
            "usage: lsf bench beams [--in SCAN.bin] [--reps 50]\n  times beam labelling + downsampling of one "
            "scan in memory (default: %s)\n",
            def.c_str());
        return 0;
    }
    std::string path = a.str("--in", def);
    int reps = int(a.integer("--reps", 50, 1, 1000000));
    lsf::PointCloud pc = lsf::read_kitti_velodyne(path);
    std::printf("bench beams: %s, %lld points\n", path.c_str(), (long long)pc.size());
    for (int target : {32, 16})
        for (bool halve : {false, true}) {
            int64_t kept = 0;
            auto t0 = std::chrono::steady_clock::now();
            for (int r = 0; r < reps; ++r) kept = lsf::beams::downsample_to(pc, target, halve).size();
            double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / reps;
            std::printf("  %2d%s  %7lld points kept  %.2f ms per scan (label + downsample)\n", target,
                        halve ? "*" : " ", (long long)kept, ms);
        }
    return 0;
}

LSF_COMMAND("downsample", "beam-based downsampling of a dataset (64 -> 32 / 16 beams, --halve for 32* / 16*)",
            run_downsample);
LSF_COMMAND("bench beams", "in-memory timing of beam labelling + downsampling", run_bench_beams);
