// AxisAlignedTargetAssigner (pcdet/models/dense_heads/target_assigner/axis_aligned_target_assigner.py,
// POS_FRACTION -1, MATCH_HEIGHT False; docs/detectors.md): per class, anchors vs that class's GT by
// nearest-BEV IoU; >= matched -> positive, < unmatched -> background, the rest ignored (-1); each
// GT's best anchors (every anchor equal to its max IoU, if > 0) are forced positive. Positives get
// ResidualCoder targets against their highest-IoU GT and a regression weight of 1. An anchor that
// would be positive for an ignored GT (negative label, its highest-IoU GT) is ignored (-1) instead.
#pragma once
#include <cstdint>
#include <vector>

#include "detectors/config/schema.h"
#include "lib/geometry/box.h"
#include "detectors/dense_heads/target_assigner/anchor_set.h"

namespace lsf::det {

// A negative label -k marks an *ignored* box of class k (ST3D negates the class of uncertain
// pseudo-labels): the anchors and ROIs it matches are neither positive nor background. KITTI label
// files cannot express it (their DontCare has no 3-D box); it exists only here, for code that makes
// GtBoxes itself (pseudo-labels).
struct GtBoxes {  // one frame's ground truth
    std::vector<float> boxes;  // (G, 7) x y z dx dy dz heading, LiDAR frame
    std::vector<int> labels;   // (G) 1-based index into CLASS_NAMES; -k = an ignored box of class k
    int64_t count() const { return int64_t(labels.size()); }
};

struct AnchorTargets {  // one frame, anchors in AnchorSet order
    std::vector<int32_t> labels;     // (N) -1 ignore, 0 background, k > 0 class k (1-based)
    std::vector<float> reg_targets;  // (N, 7) ResidualCoder codes, zero except positives
    std::vector<float> reg_weights;  // (N) 1 for positives, else 0
    int64_t num_positives() const;
};

class AxisAlignedTargetAssigner {
public:
    AxisAlignedTargetAssigner(const AnchorHeadConfig& cfg, const AnchorSet& anchors);
    AnchorTargets assign(const GtBoxes& gt) const;

private:
    struct ClassAnchors {           // one class's anchors, in AnchorSet order
        std::vector<int64_t> index;  // (Nc) rows of the AnchorSet
        std::vector<Box3D> boxes;    // (Nc) the same anchors as boxes (for the IoU matrix)
        double matched, unmatched;
    };
    const AnchorSet& anchors_;
    std::vector<ClassAnchors> classes_;
};

}  // namespace lsf::det
