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
        } else if (c.name == "gt_sampling") {
            continue;  // applied before the world augmentations (DetectionDataset::get_item)
        } else {
            LSF_FAIL("%s: augmentation '%s' is not wired into the training data pipeline yet; disable it with "
                     "--set DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST %s",
                     where.c_str(), c.name.c_str(), c.name.c_str());
        }
    }
    return g;
}

// "Car:15" -> {"Car", 15}; `what` names the key in errors.
std::map<std::string, int> class_counts(const std::vector<std::string>& v, const char* what, const std::string& where) {
    std::map<std::string, int> m;
    for (const std::string& s : v) {
        const size_t colon = s.find(':');
        long long n = -1;
        LSF_CHECK(colon != std::string::npos && colon > 0 && parse_int(s.substr(colon + 1), &n) && n >= 0 &&
                      n <= 1000000,
                  "%s: %s entry '%s' must be CLASS:COUNT, e.g. Car:15", where.c_str(), what, s.c_str());
        m[s.substr(0, colon)] = int(n);
    }
    return m;
}

// The gt_sampling entry of DATA_AUGMENTOR (OpenPCDet database_sampler.py) as lib/augment's config.
augment::GtSamplingConfig gt_sampling_config(const AugmentorConfig& c, const std::vector<std::string>& classes,
                                             const std::string& where) {
    augment::GtSamplingConfig g;
    g.sample_groups.clear();
    for (const auto& [name, n] : class_counts(c.sample_groups, "SAMPLE_GROUPS", where))
        if (std::find(classes.begin(), classes.end(), name) != classes.end()) g.sample_groups[name] = n;
    g.min_points = class_counts(c.prepare.filter_by_min_points, "PREPARE.filter_by_min_points", where);
    const auto& d = c.prepare.filter_by_difficulty;
    g.skip_no_difficulty = std::find(d.begin(), d.end(), -1) != d.end();
    for (int v : d)
        LSF_CHECK(v == -1, "%s: PREPARE.filter_by_difficulty supports [-1] (drop objects without a KITTI "
                  "difficulty) or [], got %d", where.c_str(), v);
    g.limit_whole_scene = c.limit_whole_scene;
    g.place_on_ground = c.use_road_plane;
    return g;
}

// DB_INFO_PATH relative to the data root; OpenPCDet's pickle name stands for lsf's database of
// the training split (`lsf gt-database ROOT` writes ROOT/lsf_gt_database_<split>.bin).
std::string gt_database_path(const AugmentorConfig& c, const std::string& root, const std::string& split) {
    LSF_CHECK(c.db_info_path.size() == 1, "gt_sampling: DB_INFO_PATH must name one database, got %zu",
              c.db_info_path.size());
    const std::string& p = c.db_info_path[0];
    if (p.size() > 4 && p.compare(p.size() - 4, 4, ".pkl") == 0) return root + "/lsf_gt_database_" + split + ".bin";
    return p.front() == '/' ? p : root + "/" + p;
}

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
                                   const std::string& split)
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
    o.min_points_of_gt = training ? d.min_points_of_gt : 0;
    if (training && cfg.lsf) {  // LSF candidate views: beam labels of the raw scan, before the crops
        const beams::BeamMethod m = beams::beam_method_from_name(cfg.lsf->beam_label);
        o.label_beams = [m](PointCloud& pc) {
            beams::BeamLabels l = beams::label_beams(pc, m);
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
    const std::string aug_where = config_origin(cfg, "DATA_CONFIG.DATA_AUGMENTOR");
    global_ = global_aug(d.data_augmentor, aug_where);  // fails early on unsupported augmentations
    for (const AugmentorConfig& c : d.data_augmentor.aug_config_list) {
        if (c.name != "gt_sampling" || in(d.data_augmentor.disable_aug_list, c.name)) continue;
        gt_cfg_ = gt_sampling_config(c, cfg.class_names, aug_where);
        const std::string path = gt_database_path(c, root, o.split);
        LSF_CHECK(file_exists(path),
                  "%s: gt_sampling needs the database %s; build it with `lsf gt-database %s --split %s` "
                  "(or disable it: --set DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST gt_sampling)",
                  cfg.source_file.c_str(), path.c_str(), root.c_str(), o.split.c_str());
        gt_db_ = std::make_shared<augment::GtDatabase>(augment::load_gt_database(path));
        LSF_CHECK(gt_db_->dim == o.num_point_features, "%s: %d floats per point, the dataset has %d (src_feature_list)",
                  path.c_str(), gt_db_->dim, o.num_point_features);
    }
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
    if (training_) {
        std::vector<uint8_t> keep(a.boxes.size());
        for (size_t j = 0; j < a.boxes.size(); ++j) keep[j] = in(cfg_.class_names, a.names[j]);
        augment::filter_boxes(&a, keep);
    }
    FrameData f;
    f.num_point_features = int(used_columns_.size());
    f.points = used_points(a.points, used_columns_, what);
    for (size_t j = 0; j < a.boxes.size(); ++j) {
        const Box3D& b = a.boxes[j];
        f.gt.boxes.insert(f.gt.boxes.end(), {float(b.x), float(b.y), float(b.z), float(b.l), float(b.w), float(b.h),
                                             float(b.yaw)});
        f.gt.labels.push_back(int(std::find(cfg_.class_names.begin(), cfg_.class_names.end(), a.names[j]) -
                                  cfg_.class_names.begin()) + 1);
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
        if (gt_db_) augment::gt_sample(*gt_db_, gt_cfg_, rng, &a);
        augment::apply_global(augment::draw_global(global_, rng), &a);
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
