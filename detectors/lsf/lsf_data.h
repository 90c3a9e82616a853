// One LSF loader item (LSF paper Sec. IV-A; docs/method.md, data of one iteration; 3DOD-LSF
// pcdet/datasets/__init__.py): the same training frame as the teacher view and K candidate views,
// the candidates beam-downsampled in memory from the loaded scan (its beam labels were made before
// the crops, DetectionDataset::load_frame). One global augmentation is drawn and replayed on every
// view; shuffling and the voxel cap are drawn per view. GT per view: CANDIDATE_GT recount (KITTI)
// drops, in a sparse view, the boxes left without a point; teacher (Waymo) keeps the full scan's GT.
#pragma once
#include <vector>

#include "detectors/datasets/dataset.h"
#include "detectors/lsf/views.h"

namespace lsf::det {

struct LsfItem {
    std::vector<FrameData> candidates;  // K views, in CANDIDATES order
    FrameData teacher;                  // the full scan (empty when not asked for)
    augment::GlobalParams global;       // the transform every view got
};

// Frame i of a training dataset built from an LSF config. Draws from the stream get_item(i, seed,
// epoch) uses, in this order: the global augmentation, each candidate's DATA_PROCESSOR, then the
// teacher's; so a single full-density candidate equals get_item(i, seed, epoch) bit for bit. An
// item with a view left without voxels is replaced as get_item replaces an empty frame
// (DetectionDataset::replace_empty, drawing on the same stream). gt_sampling is not supported with
// candidate views (checked).
LsfItem lsf_item(const DetectionDataset& data, int64_t i, uint64_t seed, int64_t epoch,
                 const std::vector<CandidateDensity>& candidates, bool candidate_gt_recount, bool with_teacher);

}  // namespace lsf::det
