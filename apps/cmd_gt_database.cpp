// `lsf gt-database ROOT`: the GT-sampling database of a KITTI-format dataset (OpenPCDet
// create_groundtruth_database): every labelled object's points, written to
// ROOT/lsf_gt_database_<split>.bin (lib/augment/gt_sampling.h), with a per-class summary.
#include <cstdio>
#include <map>

#include "apps/cli.h"
#include "lib/augment/gt_sampling.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "lib/io/run_folder.h"

static int run_gt_database(int argc, char** argv) {
    lsf::app::Args a(argc, argv, {"--split", "--out", "--velodyne-dir"}, {"--help"});
    if (a.has("--help") || a.positional().size() != 1) {
        std::printf(
            "usage: lsf gt-database ROOT [--split train] [--velodyne-dir velodyne] [--out FILE]\n"
            "  writes ROOT/lsf_gt_database_<split>.bin (objects' points relative to their box centre)\n"
            "  --split: an ImageSets name (its file must exist) or 'all' for every frame\n");
        return a.has("--help") ? 0 : 1;
    }
    std::string root = a.positional()[0];
    lsf::KittiDatasetOptions opts;
    opts.split = a.str("--split", "train");
    opts.velodyne_dir = a.str("--velodyne-dir", "velodyne");
    lsf::KittiDataset ds(root, opts);  // a split name without its ImageSets file is an error
    LSF_CHECK(ds.size() > 0, "gt-database: no frames in split '%s' of %s", opts.split.c_str(), root.c_str());
    lsf::augment::GtDatabase db = lsf::augment::build_gt_database(ds);
    std::string out = a.str("--out", root + "/lsf_gt_database_" + opts.split + ".bin");
    lsf::check_not_same(out, root + "/ImageSets/" + opts.split + ".txt", "gt-database");
    if (lsf::file_exists(out))  // by file identity: a --out that is one of the inputs is refused
        for (const std::string& id : ds.ids())
            for (const std::string& in : {ds.velodyne_path(id), ds.label_path(id), ds.calib_path(id), ds.ring_path(id)})
                lsf::check_not_same(out, in, "gt-database");
    lsf::augment::save_gt_database(out, db);
    std::map<std::string, std::pair<int64_t, int64_t>> per;  // objects, points
    for (const auto& e : db.entries) {
        per[e.name].first += 1;
        per[e.name].second += e.num_points(db.dim);
    }
    std::printf("gt-database: %lld frames -> %s: %zu objects\n", (long long)ds.size(), out.c_str(), db.entries.size());
    for (const auto& [name, c] : per)
        std::printf("  %-12s %6lld objects, %.1f points each\n", name.c_str(), (long long)c.first,
                    double(c.second) / double(std::max<int64_t>(c.first, 1)));
    return 0;
}

LSF_COMMAND("gt-database", "build the GT-sampling database of a dataset", run_gt_database);
