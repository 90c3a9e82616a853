// KittiDataset: a lazily loaded index over a KITTI-format root (see kitti_dataset.h), following
// pcdet/datasets/kitti/kitti_dataset.py (get_lidar, get_label, get_calib, get_fov_flag) and
// the POINT_CLOUD_RANGE mask of pcdet/datasets/processor/data_processor.py.
#include "lib/io/kitti_dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"

namespace lsf {

namespace fs = std::filesystem;

std::vector<std::string> list_frame_ids(const std::string& dir, const std::string& ext) {
    std::error_code ec;
    LSF_CHECK(fs::is_directory(dir, ec), "%s: not a directory", dir.c_str());
    std::vector<std::string> ids;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        std::string name = e.path().filename().string();
        if (name.size() > ext.size() && name.compare(name.size() - ext.size(), ext.size(), ext) == 0 &&
            name.find(".tmp.") == std::string::npos)
            ids.push_back(name.substr(0, name.size() - ext.size()));
    }
    LSF_CHECK(!ec, "%s: cannot list (%s)", dir.c_str(), ec.message().c_str());
    std::sort(ids.begin(), ids.end());
    return ids;
}

std::vector<std::string> list_splits(const std::string& root) {
    std::vector<std::string> out;
    std::error_code ec;
    if (!fs::is_directory(root + "/ImageSets", ec)) return out;
    for (const auto& e : fs::directory_iterator(root + "/ImageSets", ec))
        if (e.path().extension() == ".txt" && e.path().filename().string().find(".tmp.") == std::string::npos)
            out.push_back(e.path().stem().string());
    std::sort(out.begin(), out.end());
    return out;
}

std::string missing_split_error(const std::string& root, const std::string& split) {
    const std::string path = root + "/ImageSets/" + split + ".txt";
    if (split.empty() || split == kAllFrames || file_exists(path)) return "";
    std::string present;
    for (const std::string& s : list_splits(root)) present += (present.empty() ? "" : ", ") + s;
    return strprintf("split '%s': no split file %s (splits here: %s; '%s' = every frame of the velodyne folder)",
                     split.c_str(), path.c_str(), present.empty() ? "none, no ImageSets/*.txt" : present.c_str(),
                     kAllFrames);
}

std::array<int, 2> read_png_size(const std::string& path) {
    FILE* f = std::fopen(path.c_str(), "rb");
    LSF_CHECK(f, "%s: cannot open", path.c_str());
    uint8_t h[24];
    size_t n = std::fread(h, 1, 24, f);
    std::fclose(f);
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    LSF_CHECK(n == 24 && std::equal(sig, sig + 8, h) && std::equal(h + 12, h + 16, "IHDR"),
              "%s: not a PNG file (bad signature or IHDR)", path.c_str());
    auto be32 = [](const uint8_t* p) { return int((uint32_t(p[0]) << 24) | (p[1] << 16) | (p[2] << 8) | p[3]); };
    int w = be32(h + 16), hh = be32(h + 20);
    LSF_CHECK(w > 0 && hh > 0, "%s: bad PNG size %d x %d", path.c_str(), w, hh);
    return {w, hh};
}

KittiDataset::KittiDataset(const std::string& root, KittiDatasetOptions opts) : root_(root), opts_(std::move(opts)) {
    base_ = root_ + "/" + opts_.subset;
    std::error_code ec;
    LSF_CHECK(fs::is_directory(base_, ec), "%s: not a KITTI root (no %s/ folder)", root_.c_str(),
              opts_.subset.c_str());
    const std::string split_file = root_ + "/ImageSets/" + opts_.split + ".txt";
    if (!opts_.split.empty() && file_exists(split_file)) {
        ids_ = read_image_set(split_file);
    } else {
        const std::string err = missing_split_error(root_, opts_.split);
        LSF_CHECK(err.empty(), "%s", err.c_str());
        ids_ = list_frame_ids(base_ + "/" + opts_.velodyne_dir, ".bin");
    }
    LSF_CHECK(opts_.num_point_features >= 4, "num_point_features must be >= 4, got %d", opts_.num_point_features);
    validate_point_limits(opts_.point_limits, root_);
}

const std::string& KittiDataset::id(int64_t i) const {
    LSF_CHECK(i >= 0 && i < size(), "frame index %lld out of range [0, %lld)", (long long)i, (long long)size());
    return ids_[size_t(i)];
}

std::string KittiDataset::velodyne_path(const std::string& id) const {
    return base_ + "/" + opts_.velodyne_dir + "/" + id + ".bin";
}
std::string KittiDataset::ring_path(const std::string& id) const { return base_ + "/ring/" + id + ".bin"; }
std::string KittiDataset::label_path(const std::string& id) const { return base_ + "/label_2/" + id + ".txt"; }
std::string KittiDataset::calib_path(const std::string& id) const { return base_ + "/calib/" + id + ".txt"; }
std::string KittiDataset::image_path(const std::string& id) const { return base_ + "/image_2/" + id + ".png"; }

KittiFrame KittiDataset::load(int64_t i) const {
    KittiFrame f;
    f.id = id(i);
    f.points = read_points_bin(velodyne_path(f.id), opts_.num_point_features);
    if (opts_.load_ring && file_exists(ring_path(f.id))) f.points.ring = read_kitti_ring(ring_path(f.id), f.points.size());
    enforce_point_limits(f.points, opts_.point_limits, opts_.on_out_of_limits, velodyne_path(f.id));
    if (opts_.label_beams) f.beams = opts_.label_beams(f.points);
    f.calib = read_kitti_calib(calib_path(f.id));
    int64_t n = f.points.size();
    if (opts_.crop_range) {
        const auto& r = opts_.point_cloud_range;
        LSF_CHECK(r[0] < r[3] && r[1] < r[4] && r[2] < r[5], "KittiDataset: crop_range needs a point_cloud_range "
                  "(got %g %g %g .. %g %g %g)", r[0], r[1], r[2], r[3], r[4], r[5]);
        std::vector<char> keep(static_cast<size_t>(n));
        // OpenPCDet mask_points_by_range checks x, y (inclusive); z is dropped later by the voxeliser,
        // here it is cropped too (inclusive) so the frame holds exactly the points of the range.
        for (int64_t k = 0; k < n; ++k) {
            const float* p = f.points.point(k);
            keep[size_t(k)] = p[0] >= r[0] && p[0] <= r[3] && p[1] >= r[1] && p[1] <= r[4] && p[2] >= r[2] && p[2] <= r[5];
        }
        keep_points(f.points, keep);
        n = f.points.size();
    }
    if (opts_.fov_points_only) {
        auto wh = read_png_size(image_path(f.id));
        f.image_width = wh[0];
        f.image_height = wh[1];
        std::vector<char> keep(static_cast<size_t>(n));
        for (int64_t k = 0; k < n; ++k) {
            const float* p = f.points.point(k);
            Vec3 uvd = rect_to_image(lidar_to_rect({p[0], p[1], p[2]}, f.calib), f.calib);
            keep[size_t(k)] = uvd[0] >= 0 && uvd[0] < wh[0] && uvd[1] >= 0 && uvd[1] < wh[1] && uvd[2] >= 0;
        }
        keep_points(f.points, keep);
    }
    if (!opts_.load_labels) return f;
    std::set<std::string> classes(opts_.classes.begin(), opts_.classes.end());
    for (const KittiObject& o : read_kitti_label(label_path(f.id))) {
        bool want = classes.empty() ? o.type != "DontCare" : classes.count(o.type) > 0;
        if (!want) continue;
        f.objects.push_back(o);
        f.boxes.push_back(camera_to_lidar(o.box, f.calib));
    }
    f.num_points_in_box = count_points_in_boxes(f.points.data.data(), size_t(f.points.size()), size_t(f.points.dim),
                                                f.boxes);
    if (opts_.min_points_of_gt > 0) {
        size_t m = 0;
        for (size_t b = 0; b < f.boxes.size(); ++b) {
            if (f.num_points_in_box[b] < opts_.min_points_of_gt) continue;
            f.objects[m] = f.objects[b];
            f.boxes[m] = f.boxes[b];
            f.num_points_in_box[m] = f.num_points_in_box[b];
            ++m;
        }
        f.objects.resize(m);
        f.boxes.resize(m);
        f.num_points_in_box.resize(m);
    }
    return f;
}

}  // namespace lsf
