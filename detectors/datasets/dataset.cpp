// DetectionDataset: see dataset.h.
#include "detectors/datasets/dataset.h"

#include <algorithm>
#include <map>

#include "detectors/config/grid_info.h"
#include "detectors/config/config.h"
#include "detectors/datasets/kitti/cross_domain.h"
#include "lib/augment/aug_frame.h"
#include "lib/augment/global.h"
#include "lib/augment/gt_sampling.h"
#include "lib/beams/beams.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf::det {
namespace {

bool in(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

// The columns of src_feature_list that used_feature_list keeps, in its order.
std::vector<int> used_columns(const DetectorConfig& cfg) {
    const auto& src = cfg.data_config.point_feature_encoding.src_feature_list;
    std::vector<int> cols;
    for (const auto& f : cfg.data_config.point_feature_encoding.used_feature_list) {
        const auto it = std::find(src.begin(), src.end(), f);
        LSF_CHECK(it != src.end(), "used feature '%s' is not in src_feature_list", f.c_str());
        cols.push_back(int(it - src.begin()));
    }
    return cols;
}

// The points' used columns, row-major; `what` names the cloud in errors.
std::vector<float> used_points(const PointCloud& pc, const std::vector<int>& cols, const std::string& what) {
    const int top = cols.empty() ? -1 : *std::max_element(cols.begin(), cols.end());
    LSF_CHECK(top < pc.dim, "%s: the points have %d features, column %d of src_feature_list is used", what.c_str(),
              pc.dim, top);
    std::vector<float> out;
    out.reserve(size_t(pc.size()) * cols.size());
    for (int64_t p = 0; p < pc.size(); ++p)
        for (int c : cols) out.push_back(pc.point(p)[c]);
    return out;
}

}  // namespace

DetectionDataset::DetectionDataset(const DetectorConfig& cfg, const std::string& root, bool training,
                                   const std::string& split, bool read_labels)
    : cfg_(cfg), training_(training) {
    const DataConfig& d = cfg.data_config;
    KittiDatasetOptions o;
    o.split = !split.empty() ? split : training ? d.data_split.train : d.data_split.test;
    if (const std::string err = missing_split_error(root, o.split); !err.empty()) {
        const std::string key = std::string("DATA_CONFIG.DATA_SPLIT.") + (training ? "train" : "test");
        throw Error(split.empty() ? config_origin(cfg, key) + ": " + key + ": " + err : err);
    }
    o.num_point_features = int(d.point_feature_encoding.src_feature_list.size());
    o.classes = training ? std::vector<std::string>{} : cfg.class_names;  // training: every box collides in gt_sampling
    o.fov_points_only = d.fov_points_only;
    o.min_points_of_gt = training && read_labels ? d.min_points_of_gt : 0;
    o.load_labels = read_labels;
    std::unique_ptr<DataAugmentor> aug;
    if (training) aug = std::make_unique<DataAugmentor>(cfg);  // validates DATA_AUGMENTOR before any file is read
    // LSF candidate views and beam re-sampling: beam labels of the raw scan, before the crops (for
    // RBRS K-means with its BEAM clusters when the scan has neither ring file nor scan order).
    if (training && (cfg.lsf || aug->beam_label_count() > 0)) {
        const beams::BeamMethod m =
            cfg.lsf ? beams::beam_method_from_name(cfg.lsf->beam_label) : beams::BeamMethod::Auto;
        const int k = cfg.lsf ? 64 : aug->beam_label_count();
        o.label_beams = [m, k](PointCloud& pc) {
            beams::BeamLabels l = beams::label_beams(pc, m, k);
            pc.ring = std::move(l.ring);
            return l.beams;
        };
    }
    o.point_limits = point_limits(cfg);
    o.on_out_of_limits = out_of_limits_policy(cfg);
    kitti_ = std::make_unique<KittiDataset>(root, o);
    used_columns_ = used_columns(cfg);
    voxels_ = voxel_config(cfg, grid_info(cfg));
    if (!training) return;
    aug->load_gt_database(root, o.split, o.num_point_features);
    global_ = aug->world();
    std::string where;
    const std::string other = aug->first_object_step(&where);
    LSF_CHECK(!cfg.lsf || other.empty(), "%s: augmentation '%s' is not supported with the LSF candidate views (world "
              "flip / rotation / scaling only); disable it (DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST)",
              where.c_str(), other.c_str());
    int world_runs = 0;
    for (const AugmentorStep& s : aug->steps()) world_runs += s.kind == AugmentorStep::Kind::World;
    LSF_CHECK(!cfg.lsf || world_runs <= 1, "%s: the LSF candidate views replay one world transform: list "
              "random_world_flip, random_world_rotation, random_world_scaling in that order",
              config_origin(cfg, "DATA_CONFIG.DATA_AUGMENTOR.AUG_CONFIG_LIST").c_str());
    augmentor_ = std::move(aug);
}

augment::AugFrame DetectionDataset::load_frame(int64_t i, int* beams) const {
    KittiFrame k = kitti_->load(i);
    if (beams) *beams = k.beams;
    augment::AugFrame a;
    a.points = std::move(k.points);
    a.boxes = std::move(k.boxes);
    for (const KittiObject& o : k.objects) a.names.push_back(o.type);
    shift_points_and_boxes(cfg_.data_config.shift_coor, &a.points, &a.boxes);  // SHIFT_COOR (ST3D), after the crops
    return a;
}

FrameData DetectionDataset::finish_frame(augment::AugFrame a, Rng& rng, const std::string& what) const {
    const std::string ignored = kIgnoredNamePrefix;
    std::vector<int> sign(a.boxes.size(), 1);  // -1: an ignored box (its name without the prefix)
    for (size_t j = 0; j < a.boxes.size(); ++j)
        if (a.names[j].rfind(ignored, 0) == 0) a.names[j] = a.names[j].substr(ignored.size()), sign[j] = -1;
    if (training_) {
        std::vector<uint8_t> keep(a.boxes.size());
        for (size_t j = 0; j < a.boxes.size(); ++j) keep[j] = in(cfg_.class_names, a.names[j]);
        std::vector<int> kept_sign;
        for (size_t j = 0; j < a.boxes.size(); ++j)
            if (keep[j]) kept_sign.push_back(sign[j]);
        sign = std::move(kept_sign);
        augment::filter_boxes(&a, keep);
    }
    FrameData f;
    f.num_point_features = int(used_columns_.size());
    f.points = used_points(a.points, used_columns_, what);
    for (size_t j = 0; j < a.boxes.size(); ++j) {
        const Box3D& b = a.boxes[j];
        f.gt.boxes.insert(f.gt.boxes.end(), {float(b.x), float(b.y), float(b.z), float(b.l), float(b.w), float(b.h),
                                             float(b.yaw)});
        f.gt.labels.push_back(sign[j] * (int(std::find(cfg_.class_names.begin(), cfg_.class_names.end(), a.names[j]) -
                                             cfg_.class_names.begin()) + 1));
    }
    process_frame(cfg_, voxels_, training_, rng, f);
    return f;
}

FrameData DetectionDataset::get_item(int64_t i, Rng& rng) const {
    return replace_empty(i, rng, [this](int64_t j, Rng& r) { return load_item(j, r); },
                         [](const FrameData& f) { return f.voxels.num_voxels == 0; });
}

namespace {
const char* kEmptyWhy = "no point inside POINT_CLOUD_RANGE after the data pipeline";
}  // namespace

void DetectionDataset::warn_empty(int64_t i) const {
    const std::string path = kitti_->velodyne_path(frame_id(i));
    warn_once("empty:" + path, strprintf("%s %s (%s): %s; %s", training_ ? "training frame" : "frame",
                                         frame_id(i).c_str(), path.c_str(), kEmptyWhy,
                                         training_ ? "replaced by a frame drawn at random"
                                                   : "its detections come from the network's biases alone"));
}

void DetectionDataset::fail_empty(int64_t i) const {
    LSF_FAIL("training data: 21 frames in a row (the last: %s, %s) have %s; check POINT_CLOUD_RANGE against the "
             "data", frame_id(i).c_str(), kitti_->velodyne_path(frame_id(i)).c_str(), kEmptyWhy);
}

FrameData DetectionDataset::load_item(int64_t i, Rng& rng) const {
    augment::AugFrame a = load_frame(i);
    if (training_) {
        augmentor_->forward(&a, rng);
    }
    return finish_frame(std::move(a), rng, "frame " + frame_id(i));
}

Rng DetectionDataset::item_rng(int64_t i, uint64_t seed, int64_t epoch) {
    return Rng::from_stream(seed, uint64_t(epoch) * 0x100000000ull + uint64_t(i));
}

FrameData DetectionDataset::get_item(int64_t i, uint64_t seed, int64_t epoch) const {
    Rng rng = item_rng(i, seed, epoch);
    return get_item(i, rng);
}

PointLimits point_limits(const DetectorConfig& cfg) {
    const PointValueLimitsConfig& c = cfg.data_config.point_value_limits;
    const auto& src = cfg.data_config.point_feature_encoding.src_feature_list;
    PointLimits l;
    l.max_abs_xyz = c.max_abs_xyz;
    LSF_CHECK(c.intensity_range.size() == 2, "config %s: DATA_CONFIG.POINT_VALUE_LIMITS.INTENSITY_RANGE needs 2 values",
              cfg.source_file.c_str());
    l.intensity_min = c.intensity_range[0];
    l.intensity_max = c.intensity_range[1];
    const auto it = std::find(src.begin(), src.end(), "intensity");
    l.intensity_column = it == src.end() ? -1 : int(it - src.begin());
    return l;
}

OutOfLimits out_of_limits_policy(const DetectorConfig& cfg) {
    return out_of_limits_from_name(cfg.data_config.point_value_limits.on_violation);
}

FrameData frame_from_cloud(const DetectorConfig& cfg, const PointCloud& pc) {
    const std::vector<int> cols = used_columns(cfg);
    PointCloud shifted = pc;  // SHIFT_COOR as for dataset frames (the caller shifts detections back)
    std::vector<Box3D> no_boxes;
    shift_points_and_boxes(cfg.data_config.shift_coor, &shifted, &no_boxes);
    FrameData f;
    f.num_point_features = int(cols.size());
    f.points = used_points(shifted, cols, "the point cloud");
    Rng unused(0);
    process_frame(cfg, voxel_config(cfg, grid_info(cfg)), false, unused, f);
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
