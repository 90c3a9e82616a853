// The training-time augmentation pipeline of DATA_CONFIG.DATA_AUGMENTOR (OpenPCDet
// pcdet/datasets/augmentor/data_augmentor.py, with the entries ST3D, DTS and PA-AUG-MD3D add to it;
// docs/configs.md "Baselines"): every AUG_CONFIG_LIST entry not in DISABLE_AUG_LIST becomes one
// step holding its lib/augment kernel's config, validated once (errors name the config file and the
// key); forward() applies the steps in list order, each drawing from the frame's RNG stream, so a
// frame's augmentation depends on (seed, epoch, index) only. Consecutive world flip / rotation /
// scaling entries in that order form one step (one augment::draw_global + apply_global, as the
// LSF candidate views replay it).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "detectors/config/schema.h"
#include "lib/augment/beam_resample.h"
#include "lib/augment/global.h"
#include "lib/augment/gt_sampling.h"
#include "lib/augment/object_rotation.h"
#include "lib/augment/object_scaling.h"
#include "lib/augment/part_aware.h"

namespace lsf::det {

// One enabled AUG_CONFIG_LIST entry (or run of world entries) as its kernel's config.
struct AugmentorStep {
    enum class Kind { GtSampling, World, ObjectScaling, ObjectSize, ObjectRotation, BeamDownsample, BeamUpsample,
                      PartAware };
    Kind kind = Kind::World;
    std::string name;   // NAME (a world run: its NAMEs joined by '+')
    std::string where;  // "config FILE: DATA_CONFIG.DATA_AUGMENTOR.AUG_CONFIG_LIST.<i>", for errors
    augment::GtSamplingConfig gt_sampling;
    std::vector<std::string> db_info_path;  // gt_sampling's DB_INFO_PATH
    augment::GlobalAugConfig world;         // identity but for the run's own parts
    augment::ObjectScalingConfig object_scaling;
    augment::ObjectSizeConfig object_size;
    augment::ObjectRotationConfig object_rotation;
    augment::BeamDownsampleConfig beam_downsample;
    augment::BeamUpsampleConfig beam_upsample;
    augment::PartAwareConfig part_aware;
    std::vector<std::string> classes;  // CLASS_NAMES: the boxes PA-AUG works on (gt_boxes_mask)
};

class DataAugmentor {
public:
    // Parses and validates the enabled entries of cfg's DATA_AUGMENTOR; loads nothing.
    explicit DataAugmentor(const DetectorConfig& cfg);

    // gt_sampling's database for `split` of `root` (`lsf gt-database`), when gt_sampling is enabled;
    // its points must have num_point_features floats.
    void load_gt_database(const std::string& root, const std::string& split, int num_point_features);

    // The steps in list order, drawing from rng.
    void forward(augment::AugFrame* f, Rng& rng) const;

    const std::vector<AugmentorStep>& steps() const { return steps_; }
    bool gt_sampling() const;
    // K-means cluster count for the beam labels a beam re-sampling step needs (its BEAM), 0 = none.
    int beam_label_count() const;
    // Every enabled world entry as one GlobalAugConfig (identity when none); it equals the one
    // World step's config when the entries form one run (what the LSF candidate views require).
    const augment::GlobalAugConfig& world() const { return world_; }
    // The first enabled entry that is neither a world augmentation nor gt_sampling ("" = none), and
    // where it is: the LSF candidate views support world augmentations only.
    std::string first_object_step(std::string* where = nullptr) const;

private:
    std::vector<AugmentorStep> steps_;
    augment::GlobalAugConfig world_;
    std::shared_ptr<const augment::GtDatabase> gt_db_;
    std::string source_;  // the config file, for database errors
};

// One step on f (what forward() does per step); db = gt_sampling's database (else unused).
void apply_step(const AugmentorStep& s, const augment::GtDatabase* db, Rng& rng, augment::AugFrame* f);

}  // namespace lsf::det
