// AxisAlignedTargetAssigner: see axis_aligned_target_assigner.h. assign_one is
// assign_targets_single line by line (argmax ties go to the lowest index, as torch on CPU), with
// ST3D's ignored GT: a negative label -k joins class k's matching and makes the anchors it wins
// (forced or >= matched) ignored, as ST3D's label -k is (its loss weights only labels >= 0).
#include "detectors/dense_heads/target_assigner/axis_aligned_target_assigner.h"

#include <algorithm>
#include <cstdlib>

#include "lib/core/check.h"
#include "lib/geometry/anchors.h"
#include "lib/geometry/iou.h"

namespace lsf::det {
namespace {

Box3D to_box(const float* b) { return {b[0], b[1], b[2], b[3], b[4], b[5], b[6]}; }

}  // namespace

int64_t AnchorTargets::num_positives() const {
    int64_t n = 0;
    for (int32_t l : labels) n += l > 0;
    return n;
}

AxisAlignedTargetAssigner::AxisAlignedTargetAssigner(const AnchorHeadConfig& cfg, const AnchorSet& anchors)
    : anchors_(anchors) {
    LSF_CHECK(cfg.target_assigner_config.pos_fraction < 0 && !cfg.target_assigner_config.match_height,
              "AxisAlignedTargetAssigner: only POS_FRACTION -1 and MATCH_HEIGHT False are implemented");
    const int A = anchors.num_anchors_per_location;
    int num_class = 0;
    for (int c : anchors.slot_class) num_class = std::max(num_class, c + 1);
    classes_.resize(size_t(num_class));
    for (int64_t i = 0; i < anchors.count(); ++i) {
        ClassAnchors& ca = classes_[size_t(anchors.slot_class[size_t(i % A)])];
        ca.index.push_back(i);
        ca.boxes.push_back(to_box(anchors.anchor(i)));
    }
    // thresholds per class: slots are in config order, so an entry's class is its first slot's
    size_t slot = 0;
    for (const AnchorGeneratorConfig& g : cfg.anchor_generator_config) {
        ClassAnchors& ca = classes_[size_t(anchors.slot_class[slot])];
        ca.matched = g.matched_threshold;
        ca.unmatched = g.unmatched_threshold;
        slot += g.anchor_sizes.size() * g.anchor_rotations.size();
    }
}

AnchorTargets AxisAlignedTargetAssigner::assign(const GtBoxes& gt) const {
    const int64_t N = anchors_.count(), G = gt.count();
    LSF_CHECK(int64_t(gt.boxes.size()) == G * 7, "target assigner: %zu box values for %lld labels", gt.boxes.size(),
              (long long)G);
    AnchorTargets t;
    t.labels.assign(size_t(N), 0);
    t.reg_targets.assign(size_t(N * 7), 0.f);
    t.reg_weights.assign(size_t(N), 0.f);
    const ResidualCoder coder;
    for (size_t c = 0; c < classes_.size(); ++c) {
        const ClassAnchors& ca = classes_[c];
        std::vector<Box3D> gts;
        std::vector<int64_t> gt_rows;
        for (int64_t g = 0; g < G; ++g) {
            const int l = gt.labels[size_t(g)];
            LSF_CHECK(l != 0 && std::abs(l) <= int(classes_.size()),
                      "target assigner: GT %lld has label %d, expected 1..%zu (or its negative: ignored)",
                      (long long)g, l, classes_.size());
            if (std::abs(l) == int(c) + 1) {  // ST3D: the class mask takes |label|
                gts.push_back(to_box(gt.boxes.data() + g * 7));
                gt_rows.push_back(g);
            }
        }
        if (gts.empty() || ca.index.empty()) continue;  // every anchor of the class is background
        const int64_t Nc = int64_t(ca.index.size()), Gc = int64_t(gts.size());
        const std::vector<double> iou = iou_matrix(ca.boxes, gts, IouKind::kBevNearest);  // (Nc, Gc)
        std::vector<int64_t> a2g(static_cast<size_t>(Nc), 0);
        std::vector<double> a2g_max(static_cast<size_t>(Nc), 0.0), g2a_max(size_t(Gc), -1.0);
        for (int64_t i = 0; i < Nc; ++i) {
            const double* row = iou.data() + i * Gc;
            for (int64_t g = 0; g < Gc; ++g) {
                if (row[g] > row[a2g[size_t(i)]]) a2g[size_t(i)] = g;
                g2a_max[size_t(g)] = std::max(g2a_max[size_t(g)], row[g]);
            }
            a2g_max[size_t(i)] = row[a2g[size_t(i)]];
        }
        for (double& m : g2a_max)
            if (m == 0.0) m = -1.0;  // a GT no anchor overlaps forces nothing
        for (int64_t i = 0; i < Nc; ++i) {
            const double* row = iou.data() + i * Gc;
            bool forced = false;
            for (int64_t g = 0; g < Gc && !forced; ++g) forced = row[g] == g2a_max[size_t(g)];
            int32_t label = -1;
            if (forced || a2g_max[size_t(i)] >= ca.matched)  // the class of its best GT; an ignored one: -1
                label = gt.labels[size_t(gt_rows[size_t(a2g[size_t(i)])])] > 0 ? int32_t(c) + 1 : -1;
            else if (a2g_max[size_t(i)] < ca.unmatched)
                label = 0;
            const int64_t n = ca.index[size_t(i)];
            t.labels[size_t(n)] = label;
            if (label > 0) {
                const float* g = gt.boxes.data() + gt_rows[size_t(a2g[size_t(i)])] * 7;
                coder.encode(g, anchors_.anchor(n), 1, t.reg_targets.data() + n * 7);
                t.reg_weights[size_t(n)] = 1.f;
            }
        }
    }
    return t;
}

}  // namespace lsf::det
