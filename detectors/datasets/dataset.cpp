// DetectionDataset: see dataset.h.
#include "detectors/datasets/dataset.h"

#include <algorithm>

#include "lib/augment/aug_frame.h"
#include "lib/core/check.h"
#include "lib/augment/global.h"

namespace lsf::det {
namespace {

bool in(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

// The world augmentations of DATA_AUGMENTOR as one GlobalAugConfig (lib/augment applies them in
// OpenPCDet's order: flip, rotation, scaling). Anything else enabled is an error for now.
augment::GlobalAugConfig global_aug(const DataAugmentorConfig& a, const std::string& where) {
    augment::GlobalAugConfig g;
    g.flip_x = g.flip_y = false;
    g.rotation = {0, 0};
    g.scaling = {1, 1};
    for (const AugmentorConfig& c : a.aug_config_list) {
        if (in(a.disable_aug_list, c.name)) continue;
        if (c.name == "random_world_flip") {
            for (const auto& axis : c.along_axis_list) {
                LSF_CHECK(axis == "x" || axis == "y", "%s: ALONG_AXIS_LIST '%s'", where.c_str(), axis.c_str());
                (axis == "x" ? g.flip_x : g.flip_y) = true;
            }
        } else if (c.name == "random_world_rotation") {
            g.rotation = {c.world_rot_angle.at(0), c.world_rot_angle.at(1)};
        } else if (c.name == "random_world_scaling") {
            g.scaling = {c.world_scale_range.at(0), c.world_scale_range.at(1)};
        } else {
            LSF_FAIL("%s: augmentation '%s' is not wired into the training data pipeline yet; disable it with "
                     "--set DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST %s",
                     where.c_str(), c.name.c_str(), c.name.c_str());
        }
    }
    return g;
}

}  // namespace

DetectionDataset::DetectionDataset(const DetectorConfig& cfg, const std::string& root, bool training,
                                   const std::string& split)
    : cfg_(cfg), training_(training) {
    const DataConfig& d = cfg.data_config;
    KittiDatasetOptions o;
    o.split = !split.empty() ? split : training ? d.data_split.train : d.data_split.test;
    o.num_point_features = int(d.point_feature_encoding.src_feature_list.size());
    o.classes = cfg.class_names;
    o.fov_points_only = d.fov_points_only;
    o.min_points_of_gt = training ? d.min_points_of_gt : 0;
    kitti_ = std::make_unique<KittiDataset>(root, o);
    const auto& src = d.point_feature_encoding.src_feature_list;
    for (const auto& f : d.point_feature_encoding.used_feature_list) {
        const auto it = std::find(src.begin(), src.end(), f);
        LSF_CHECK(it != src.end(), "used feature '%s' is not in src_feature_list", f.c_str());
        used_columns_.push_back(int(it - src.begin()));
    }
    if (training) (void)global_aug(d.data_augmentor, cfg.source_file);  // fail early on unsupported augmentations
}

FrameData DetectionDataset::get_item(int64_t i, Rng& rng) const {
    KittiFrame k = kitti_->load(i);
    augment::AugFrame a;
    a.points = std::move(k.points);
    for (size_t j = 0; j < k.boxes.size(); ++j)
        if (in(cfg_.class_names, k.objects[j].type)) {
            a.boxes.push_back(k.boxes[j]);
            a.names.push_back(k.objects[j].type);
        }
    if (training_) augment::apply_global(augment::draw_global(global_aug(cfg_.data_config.data_augmentor, cfg_.source_file), rng), &a);
    FrameData f;
    f.num_point_features = int(used_columns_.size());
    const int dim = a.points.dim;
    f.points.reserve(size_t(a.points.size()) * used_columns_.size());
    for (int64_t p = 0; p < a.points.size(); ++p)
        for (int c : used_columns_) {
            LSF_CHECK(c < dim, "frame %s: points have %d features, column %d is used", k.id.c_str(), dim, c);
            f.points.push_back(a.points.point(p)[c]);
        }
    for (size_t j = 0; j < a.boxes.size(); ++j) {
        const Box3D& b = a.boxes[j];
        f.gt.boxes.insert(f.gt.boxes.end(), {float(b.x), float(b.y), float(b.z), float(b.l), float(b.w), float(b.h),
                                             float(b.yaw)});
        f.gt.labels.push_back(int(std::find(cfg_.class_names.begin(), cfg_.class_names.end(), a.names[j]) -
                                  cfg_.class_names.begin()) + 1);
    }
    process_frame(cfg_, training_, rng, f);
    return f;
}

FrameData DetectionDataset::get_item(int64_t i, uint64_t seed, int64_t epoch) const {
    Rng rng = Rng::from_stream(seed, uint64_t(epoch) * 0x100000000ull + uint64_t(i));
    return get_item(i, rng);
}

FrameData frame_from_cloud(const DetectorConfig& cfg, const PointCloud& pc) {
    const auto& src = cfg.data_config.point_feature_encoding.src_feature_list;
    FrameData f;
    f.num_point_features = 0;
    for (const auto& name : cfg.data_config.point_feature_encoding.used_feature_list) {
        const int c = int(std::find(src.begin(), src.end(), name) - src.begin());
        LSF_CHECK(c < int(src.size()), "used feature '%s' is not in src_feature_list", name.c_str());
        LSF_CHECK(c < pc.dim, "the point cloud has %d features; '%s' is column %d of src_feature_list", pc.dim,
                  name.c_str(), c);
        ++f.num_point_features;
    }
    for (int64_t p = 0; p < pc.size(); ++p)
        for (const auto& name : cfg.data_config.point_feature_encoding.used_feature_list)
            f.points.push_back(pc.point(p)[std::find(src.begin(), src.end(), name) - src.begin()]);
    Rng unused(0);
    process_frame(cfg, false, unused, f);
    return f;
}

std::vector<const sparse::Voxels*> Batch::voxels() const {
    std::vector<const sparse::Voxels*> v;
    for (const FrameData& f : frames) v.push_back(&f.voxels);
    return v;
}

std::vector<GtBoxes> Batch::gt() const {
    std::vector<GtBoxes> g;
    for (const FrameData& f : frames) g.push_back(f.gt);
    return g;
}

}  // namespace lsf::det
