// A detection dataset as OpenPCDet's DatasetTemplate + KittiDataset see it (pcdet/datasets/
// dataset.py prepare_data, kitti/kitti_dataset.py __getitem__): frames of a KITTI-format root
// (real KITTI, converted Waymo or `lsf simulate` output; lib/io/kitti_dataset.h) filtered to
// CLASS_NAMES, augmented in training (DATA_AUGMENTOR through augmentor/data_augmentor.h:
// gt_sampling from the database of `lsf gt-database`, world flip / rotation / scaling, the object,
// beam and part-aware augmentations of the baselines, in list order), reduced to
// used_feature_list, then DATA_PROCESSOR (data_processor.h).
// Each item draws from its own RNG stream (seed, epoch, index): results do not depend on order.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/datasets/augmentor/data_augmentor.h"
#include "detectors/datasets/processor/data_processor.h"
#include "lib/augment/global.h"
#include "lib/augment/gt_sampling.h"
#include "lib/io/kitti_dataset.h"

namespace lsf::det {

class DetectionDataset {
public:
    // split: "" = DATA_SPLIT.train (training) or DATA_SPLIT.test. read_labels false: label_2 is never
    // opened and frames come without boxes (ST3D's unlabelled target, detectors/self_training/).
    DetectionDataset(const DetectorConfig& cfg, const std::string& root, bool training, const std::string& split = "",
                     bool read_labels = true);

    int64_t size() const { return kitti_->size(); }
    const std::string& frame_id(int64_t i) const { return kitti_->id(i); }
    const KittiDataset& kitti() const { return *kitti_; }
    bool training() const { return training_; }

    // One processed frame; rng seeds augmentation and shuffling. A training frame left without
    // voxels (no point in POINT_CLOUD_RANGE) is replaced by an index drawn from rng, with a warning
    // naming it once; at test time it is returned as it is (warned once).
    FrameData get_item(int64_t i, Rng& rng) const;
    FrameData get_item(int64_t i, uint64_t seed, int64_t epoch) const;
    // The RNG stream get_item(i, seed, epoch) draws from.
    static Rng item_rng(int64_t i, uint64_t seed, int64_t epoch);

    // The two halves of get_item, for callers that make several views of one frame (LSF
    // candidates): frame i as loaded (crops, MIN_POINTS_OF_GT; with an LSF section in a training
    // config, points.ring holds beam labels made before the crops and *beams their count), and one
    // view's finish: class filter (training), used features, GT rows, DATA_PROCESSOR drawing from rng.
    augment::AugFrame load_frame(int64_t i, int* beams = nullptr) const;
    FrameData finish_frame(augment::AugFrame a, Rng& rng, const std::string& what) const;
    const augment::GlobalAugConfig& global_augmentation() const { return global_; }
    bool gt_sampling() const { return augmentor_ && augmentor_->gt_sampling(); }
    const DataAugmentor* augmentor() const { return augmentor_.get(); }  // training only, else null

    // get_item's empty-frame rule for any item of frame i (one view or several): make(i, rng) builds
    // it; while empty(item) (a view without voxels) in training, the frame is named once and
    // replaced by make(j, rng), j drawn from rng (at most 20 times, then an error); at test time it
    // is returned as it is (named once).
    template <class Make, class Empty>
    auto replace_empty(int64_t i, Rng& rng, const Make& make, const Empty& empty) const -> decltype(make(i, rng));

private:
    FrameData load_item(int64_t i, Rng& rng) const;  // frame i through the pipeline, as it is
    void warn_empty(int64_t i) const;               // frame i came out empty (once per frame)
    [[noreturn]] void fail_empty(int64_t i) const;  // 21 empty frames in a row, the last i

    DetectorConfig cfg_;
    bool training_;
    std::unique_ptr<KittiDataset> kitti_;
    std::vector<int> used_columns_;  // columns of the stored points that used_feature_list keeps
    sparse::VoxelConfig voxels_;     // the voxeliser's grid and caps (voxel_config)
    augment::GlobalAugConfig global_;  // the world augmentations (training)
    std::shared_ptr<const DataAugmentor> augmentor_;  // DATA_AUGMENTOR (training), else null
};

template <class Make, class Empty>
auto DetectionDataset::replace_empty(int64_t i, Rng& rng, const Make& make, const Empty& empty) const
    -> decltype(make(i, rng)) {
    // An empty training frame would leave BatchNorm nothing to normalise: it is replaced by another
    // index drawn from the item's stream, as OpenPCDet's prepare_data replaces a frame left without
    // boxes (deterministic: the same seed, epoch and index draw the same replacement).
    auto item = make(i, rng);
    for (int replaced = 0; empty(item); ++replaced) {
        if (training_ && replaced == 20) fail_empty(i);
        warn_empty(i);
        if (!training_) return item;
        i = int64_t(rng.below(uint64_t(size())));
        item = make(i, rng);
    }
    return item;
}

// A box named kIgnoredNamePrefix + "Car" in an AugFrame is an ignored Car box: finish_frame keeps it
// with label -k (ST3D's uncertain pseudo-labels; the target assigners ignore what it overlaps).
constexpr const char* kIgnoredNamePrefix = "ignored:";

// One raw point cloud (src_feature_list columns, e.g. from lsf detect) through the test-time
// pipeline: SHIFT_COOR, used features, crop, voxels. No labels.
FrameData frame_from_cloud(const DetectorConfig& cfg, const PointCloud& pc);

// DATA_CONFIG.POINT_VALUE_LIMITS as lib/io's limits: the intensity range applies to the column
// of 'intensity' in src_feature_list (none when absent).
PointLimits point_limits(const DetectorConfig& cfg);
OutOfLimits out_of_limits_policy(const DetectorConfig& cfg);

// The frames of a batch, as SECONDNet::forward and loss want them.
struct Batch {
    std::vector<FrameData> frames;
    std::vector<const sparse::Voxels*> voxels() const;
    std::vector<GtBoxes> gt() const;
};

}  // namespace lsf::det
