// DataAugmentor: see data_augmentor.h. Each NAME's keys are those of its upstream augmentor:
// OpenPCDet (gt_sampling, random_world_*), ST3D (random_object_scaling, normalize_object_size,
// random_object_rotation), DTS (random_beam_downsample, random_beam_upsample), PA-AUG-MD3D (pa_aug).
#include "detectors/datasets/augmentor/data_augmentor.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "detectors/config/config.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf::det {
namespace {

using Kind = AugmentorStep::Kind;

bool in(const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
}

// "Car:15" -> {"Car", 15}; `what` names the key in errors.
std::map<std::string, int> class_counts(const std::vector<std::string>& v, const char* what, const std::string& where) {
    std::map<std::string, int> m;
    for (const std::string& s : v) {
        const size_t colon = s.find(':');
        long long n = -1;
        LSF_CHECK(
            colon != std::string::npos && colon > 0 && parse_int(s.substr(colon + 1), &n) && n >= 0 && n <= 1000000,
            "%s.%s: entry '%s' must be CLASS:COUNT, e.g. Car:15", where.c_str(), what, s.c_str());
        m[s.substr(0, colon)] = int(n);
    }
    return m;
}

// The gt_sampling entry (OpenPCDet database_sampler.py) as lib/augment's config.
augment::GtSamplingConfig gt_sampling_config(const AugmentorConfig& c, const std::vector<std::string>& classes,
                                             const std::string& where) {
    augment::GtSamplingConfig g;
    g.sample_groups.clear();
    for (const auto& [name, n] : class_counts(c.sample_groups, "SAMPLE_GROUPS", where))
        if (in(classes, name)) g.sample_groups[name] = n;
    g.min_points = class_counts(c.prepare.filter_by_min_points, "PREPARE.filter_by_min_points", where);
    const auto& d = c.prepare.filter_by_difficulty;
    g.skip_no_difficulty = std::find(d.begin(), d.end(), -1) != d.end();
    for (int v : d)
        LSF_CHECK(v == -1,
                  "%s.PREPARE.filter_by_difficulty: supports [-1] (drop objects without a KITTI difficulty) "
                  "or [], got %d",
                  where.c_str(), v);
    g.limit_whole_scene = c.limit_whole_scene;
    g.place_on_ground = c.use_road_plane;
    return g;
}

// A [lo, hi] range key: two values, lo <= hi, both in [min, max].
std::array<double, 2> range2(const std::vector<double>& v, double min, double max, const std::string& key) {
    LSF_CHECK(v.size() == 2 && std::isfinite(v[0]) && std::isfinite(v[1]) && v[0] <= v[1] && v[0] >= min && v[1] <= max,
              "%s: expected [lo, hi] with %g <= lo <= hi <= %g, got %zu values", key.c_str(), min, max, v.size());
    return {v[0], v[1]};
}

void check_probs(const std::vector<double>& p, const std::string& key) {
    for (size_t i = 0; i < p.size(); ++i)
        LSF_CHECK(p[i] >= 0 && p[i] <= 1, "%s: entry %zu is %g, outside [0, 1]", key.c_str(), i, p[i]);
}

// Rank of a world entry in OpenPCDet's canonical order (flip, rotation, scaling); -1 = not world.
int world_rank(const std::string& n) {
    return n == "random_world_flip" ? 0 : n == "random_world_rotation" ? 1 : n == "random_world_scaling" ? 2 : -1;
}

augment::GlobalAugConfig identity_world() {
    augment::GlobalAugConfig g;
    g.flip_x = g.flip_y = false;
    g.rotation = {0, 0};
    g.scaling = {1, 1};
    return g;
}

// Adds a world entry's part to g. `at` = where + ".", the key prefix in errors.
void add_world(const AugmentorConfig& c, const std::string& at, augment::GlobalAugConfig* g) {
    if (c.name == "random_world_flip") {
        for (const auto& axis : c.along_axis_list) {
            LSF_CHECK(axis == "x" || axis == "y", "%sALONG_AXIS_LIST: '%s' (expected x or y)", at.c_str(),
                      axis.c_str());
            (axis == "x" ? g->flip_x : g->flip_y) = true;
        }
    } else if (c.name == "random_world_rotation") {
        g->rotation = range2(c.world_rot_angle, -2 * M_PI, 2 * M_PI, at + "WORLD_ROT_ANGLE");
    } else {
        g->scaling = range2(c.world_scale_range, 1e-3, 1e3, at + "WORLD_SCALE_RANGE");
        LSF_CHECK(g->scaling[0] > 0, "%sWORLD_SCALE_RANGE: must be positive", at.c_str());
    }
}

// The step of a non-world entry. `at` = where + ".".
AugmentorStep make_step(const AugmentorConfig& c, const DetectorConfig& cfg, const std::string& where) {
    const std::string at = where + ".";
    AugmentorStep s;
    s.name = c.name;
    s.where = where;
    s.classes = cfg.class_names;
    const std::string& n = c.name;
    if (n == "gt_sampling") {
        s.kind = Kind::GtSampling;
        s.gt_sampling = gt_sampling_config(c, cfg.class_names, where);
        s.db_info_path = c.db_info_path;
    } else if (n == "random_object_scaling") {
        s.kind = Kind::ObjectScaling;
        s.object_scaling.range = range2(c.scale_uniform_noise, 1e-3, 1e3, at + "SCALE_UNIFORM_NOISE");
        s.object_scaling.classes = cfg.class_names;
    } else if (n == "normalize_object_size") {
        s.kind = Kind::ObjectSize;
        LSF_CHECK(c.size_res.size() == 3, "%sSIZE_RES: expected [dl, dw, dh], got %zu values", at.c_str(),
                  c.size_res.size());
        for (int k = 0; k < 3; ++k) {
            LSF_CHECK(std::isfinite(c.size_res[k]) && std::fabs(c.size_res[k]) <= 20,
                      "%sSIZE_RES: %g is not a size "
                      "residual in metres (|x| <= 20)",
                      at.c_str(), c.size_res[k]);
            s.object_size.size_res[k] = c.size_res[k];
        }
        s.object_size.classes = cfg.class_names;
    } else if (n == "random_object_rotation") {
        s.kind = Kind::ObjectRotation;
        LSF_CHECK(c.rot_prob >= 0 && c.rot_prob <= 1, "%sROT_PROB: %g is outside [0, 1]", at.c_str(), c.rot_prob);
        s.object_rotation.prob = c.rot_prob;
        s.object_rotation.range = range2(c.rot_uniform_noise, -2 * M_PI, 2 * M_PI, at + "ROT_UNIFORM_NOISE");
        s.object_rotation.classes = cfg.class_names;
    } else if (n == "random_beam_downsample" || n == "random_beam_upsample") {
        const bool down = n == "random_beam_downsample";
        LSF_CHECK(c.beam >= (down ? 1 : 2) && c.beam <= 256, "%sBEAM: %d is outside [%d, 256]", at.c_str(), c.beam,
                  down ? 1 : 2);
        LSF_CHECK(int(c.beam_prob.size()) == c.beam || c.beam_prob.size() == 1 ||
                      (!down && int(c.beam_prob.size()) == c.beam - 1),
                  "%sBEAM_PROB: lists %zu probabilities, BEAM is %d (one per beam%s, or one for all)", at.c_str(),
                  c.beam_prob.size(), c.beam, down ? "" : " or per adjacent pair");
        check_probs(c.beam_prob, at + "BEAM_PROB");
        // DTS also takes one number for every beam (its dts.yaml: BEAM_PROB: 0.80), written [0.8] here.
        const std::vector<double> prob =
            c.beam_prob.size() == 1 ? std::vector<double>(size_t(c.beam), c.beam_prob[0]) : c.beam_prob;
        LSF_CHECK(c.phi_threshold > 0 && c.phi_threshold <= M_PI, "%sPHI_THRESHOLD: %g rad is outside (0, pi]",
                  at.c_str(), c.phi_threshold);
        if (down) {
            s.kind = Kind::BeamDownsample;
            s.beam_downsample.keep_prob = prob;
            s.beam_downsample.kmeans_beams = c.beam;
            LSF_CHECK(c.beam_min_points_of_gt >= 0 && c.beam_min_points_of_gt <= 1000000,
                      "%sMIN_POINTS_OF_GT: %d is negative or too large", at.c_str(), c.beam_min_points_of_gt);
            s.beam_downsample.min_points_of_gt = c.filter_gt_boxes ? c.beam_min_points_of_gt : 0;
        } else {
            s.kind = Kind::BeamUpsample;
            s.beam_upsample.pair_prob = prob;
            s.beam_upsample.max_dphi = c.phi_threshold;
            s.beam_upsample.kmeans_beams = c.beam;
        }
    } else if (n == "pa_aug") {
        s.kind = Kind::PartAware;
        try {
            s.part_aware = augment::part_aware_config_from_string(c.exp_name);
        } catch (const Error& e) {
            throw Error(at + "EXP_NAME: " + e.what());
        }
    } else {
        LSF_FAIL("%sNAME: augmentation '%s' has no training-time implementation", at.c_str(), n.c_str());
    }
    return s;
}

// PA-AUG on the boxes of `classes` only (PA-AUG-MD3D applies gt_boxes_mask first): the other boxes
// are held aside, their points left to the kernel as background, and appended again after.
void part_aware_on_classes(const AugmentorStep& s, Rng& rng, augment::AugFrame* f) {
    augment::AugFrame others;
    std::vector<uint8_t> keep(f->boxes.size());
    for (size_t j = 0; j < f->boxes.size(); ++j) {
        keep[j] = augment::box_selected(s.classes, f->names[j]);
        if (!keep[j]) others.boxes.push_back(f->boxes[j]), others.names.push_back(f->names[j]);
    }
    augment::filter_boxes(f, keep);
    augment::part_aware_augment(s.part_aware, rng, f);
    f->boxes.insert(f->boxes.end(), others.boxes.begin(), others.boxes.end());
    f->names.insert(f->names.end(), others.names.begin(), others.names.end());
}

}  // namespace

DataAugmentor::DataAugmentor(const DetectorConfig& cfg) : world_(identity_world()), source_(cfg.source_file) {
    const DataAugmentorConfig& a = cfg.data_config.data_augmentor;
    const std::string list_key = "DATA_CONFIG.DATA_AUGMENTOR.AUG_CONFIG_LIST";
    int last_rank = 3;  // rank of the previous entry when it was a world entry, else 3 (start a new run)
    for (size_t i = 0; i < a.aug_config_list.size(); ++i) {
        const AugmentorConfig& c = a.aug_config_list[i];
        if (in(a.disable_aug_list, c.name)) continue;
        const std::string key = list_key + "." + std::to_string(i);
        const std::string where = config_origin(cfg, key) + ": " + key;
        const int rank = world_rank(c.name);
        if (rank < 0) {
            steps_.push_back(make_step(c, cfg, where));
            last_rank = 3;
            continue;
        }
        if (last_rank == 3 || rank <= last_rank) {  // a new run: the previous entry was not world, or order breaks
            AugmentorStep s;
            s.kind = Kind::World;
            s.name = c.name;
            s.where = where;
            s.world = identity_world();
            steps_.push_back(s);
        } else {
            steps_.back().name += "+" + c.name;
        }
        add_world(c, where + ".", &steps_.back().world);
        add_world(c, where + ".", &world_);
        last_rank = rank;
    }
}

void DataAugmentor::load_gt_database(const std::string& root, const std::string& split, int num_point_features) {
    for (const AugmentorStep& s : steps_) {
        if (s.kind != Kind::GtSampling) continue;
        // DB_INFO_PATH relative to the data root; OpenPCDet's pickle name stands for lsf's database of
        // the split (`lsf gt-database ROOT` writes ROOT/lsf_gt_database_<split>.bin).
        LSF_CHECK(s.db_info_path.size() == 1, "%s.DB_INFO_PATH: must name one database, got %zu", s.where.c_str(),
                  s.db_info_path.size());
        const std::string& p = s.db_info_path[0];
        const bool pkl = p.size() > 4 && p.compare(p.size() - 4, 4, ".pkl") == 0;
        const std::string path = pkl                ? root + "/lsf_gt_database_" + split + ".bin"
                                 : p.front() == '/' ? p
                                                    : root + "/" + p;
        LSF_CHECK(file_exists(path),
                  "%s: gt_sampling needs the database %s; build it with `lsf gt-database %s --split %s` "
                  "(or disable it: --set DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST gt_sampling)",
                  source_.c_str(), path.c_str(), root.c_str(), split.c_str());
        gt_db_ = std::make_shared<augment::GtDatabase>(augment::load_gt_database(path));
        LSF_CHECK(gt_db_->dim == num_point_features, "%s: %d floats per point, the dataset has %d (src_feature_list)",
                  path.c_str(), gt_db_->dim, num_point_features);
    }
}

bool DataAugmentor::gt_sampling() const {
    for (const AugmentorStep& s : steps_)
        if (s.kind == Kind::GtSampling) return true;
    return false;
}

int DataAugmentor::beam_label_count() const {
    for (const AugmentorStep& s : steps_) {
        if (s.kind == Kind::BeamDownsample) return s.beam_downsample.kmeans_beams;
        if (s.kind == Kind::BeamUpsample) return s.beam_upsample.kmeans_beams;
    }
    return 0;
}

std::string DataAugmentor::first_object_step(std::string* where) const {
    for (const AugmentorStep& s : steps_) {
        if (s.kind == Kind::World || s.kind == Kind::GtSampling) continue;
        if (where) *where = s.where;
        return s.name;
    }
    return "";
}

void apply_step(const AugmentorStep& s, const augment::GtDatabase* db, Rng& rng, augment::AugFrame* f) {
    switch (s.kind) {
        case Kind::GtSampling:
            LSF_CHECK(db, "%s: gt_sampling has no database loaded", s.where.c_str());
            augment::gt_sample(*db, s.gt_sampling, rng, f);
            break;
        case Kind::World: augment::apply_global(augment::draw_global(s.world, rng), f); break;
        case Kind::ObjectScaling: augment::random_object_scaling(s.object_scaling, rng, f); break;
        case Kind::ObjectSize: augment::normalize_object_size(s.object_size, f); break;
        case Kind::ObjectRotation: augment::random_object_rotation(s.object_rotation, rng, f); break;
        case Kind::BeamDownsample: augment::random_beam_downsample(s.beam_downsample, rng, f); break;
        case Kind::BeamUpsample: augment::random_beam_upsample(s.beam_upsample, rng, f); break;
        case Kind::PartAware: part_aware_on_classes(s, rng, f); break;
    }
}

void DataAugmentor::forward(augment::AugFrame* f, Rng& rng) const {
    for (const AugmentorStep& s : steps_) {
        try {
            apply_step(s, gt_db_.get(), rng, f);
        } catch (const Error& e) {  // a frame the step cannot take (e.g. more beams than BEAM_PROB lists)
            throw Error(s.where + " (" + s.name + "): " + e.what());
        }
    }
}

}  // namespace lsf::det
