// ProposalTargetLayer: see proposal_target_layer.h; subsample and sample_bg follow
// subsample_rois / sample_bg_inds branch by branch.
#include "detectors/roi_heads/target_assigner/proposal_target_layer.h"

#include <algorithm>
#include <cstdlib>
#include <cmath>

#include "detectors/train_utils/divergence.h"
#include "lib/geometry/iou.h"

namespace lsf::det {
namespace {

std::vector<int64_t> draw_with_replacement(const std::vector<int64_t>& from, int64_t n, Rng& rng) {
    std::vector<int64_t> out;
    for (int64_t i = 0; i < n; ++i) out.push_back(from[size_t(rng.below(uint64_t(from.size())))]);
    return out;
}

std::vector<int64_t> sample_bg(const std::vector<int64_t>& hard, const std::vector<int64_t>& easy, int64_t n,
                               double hard_ratio, Rng& rng) {
    if (!hard.empty() && !easy.empty()) {
        const int64_t n_hard = std::min<int64_t>(int64_t(double(n) * hard_ratio), int64_t(hard.size()));
        std::vector<int64_t> out = draw_with_replacement(hard, n_hard, rng);
        const std::vector<int64_t> e = draw_with_replacement(easy, n - n_hard, rng);
        out.insert(out.end(), e.begin(), e.end());
        return out;
    }
    return draw_with_replacement(hard.empty() ? easy : hard, n, rng);
}

// Canonical GT (SECONDHead.assign_targets): centre and heading relative to the ROI, rotated by
// -roi_heading, heading flipped into (-pi/2, pi/2].
void canonical(const float* roi, const float* gt, float* out) {
    const double two_pi = 2 * M_PI;
    const double ry = std::fmod(std::fmod(double(roi[6]), two_pi) + two_pi, two_pi);
    const double dx = gt[0] - roi[0], dy = gt[1] - roi[1];
    const double c = std::cos(-ry), s = std::sin(-ry);
    out[0] = float(dx * c - dy * s);
    out[1] = float(dx * s + dy * c);
    out[2] = gt[2] - roi[2];
    out[3] = gt[3];
    out[4] = gt[4];
    out[5] = gt[5];
    double h = std::fmod(std::fmod(double(gt[6]) - ry, two_pi) + two_pi, two_pi);
    if (h > M_PI * 0.5 && h < M_PI * 1.5) h = std::fmod(h + M_PI, two_pi);
    if (h > M_PI) h -= two_pi;
    out[6] = float(std::clamp(h, -M_PI / 2, M_PI / 2));
}

}  // namespace

std::vector<int64_t> ProposalTargetLayer::subsample(const std::vector<float>& iou, Rng& rng) const {
    const int64_t R = cfg_.roi_per_image;
    const int64_t fg_per_image = int64_t(std::lround(cfg_.fg_ratio * double(R)));
    const double fg_thresh = std::min(cfg_.reg_fg_thresh, cfg_.cls_fg_thresh);
    std::vector<int64_t> fg, hard, easy;
    for (size_t i = 0; i < iou.size(); ++i) {
        if (iou[i] >= fg_thresh) fg.push_back(int64_t(i));
        if (iou[i] < cfg_.cls_bg_thresh_lo) easy.push_back(int64_t(i));
        else if (iou[i] < cfg_.reg_fg_thresh) hard.push_back(int64_t(i));
    }
    const size_t n_bg = hard.size() + easy.size();
    // A finite IoU is always foreground or background: only NaN IoUs (boxes so large their volume
    // overflows, from a diverged model) leave nothing to sample (OpenPCDet: "ERROR: FG=0, BG=0").
    if (fg.empty() && n_bg == 0)
        throw DivergedError(strprintf("ProposalTargetLayer: degenerate proposals (the IoU of all %zu ROIs with the "
                                      "ground truth is NaN)", iou.size()));
    if (!fg.empty() && n_bg > 0) {
        const int64_t n_fg = std::min<int64_t>(fg_per_image, int64_t(fg.size()));
        const std::vector<int64_t> perm = rng.permutation(int64_t(fg.size()));
        std::vector<int64_t> out;
        for (int64_t i = 0; i < n_fg; ++i) out.push_back(fg[size_t(perm[size_t(i)])]);
        const std::vector<int64_t> bg = sample_bg(hard, easy, R - n_fg, cfg_.hard_bg_ratio, rng);
        out.insert(out.end(), bg.begin(), bg.end());
        return out;
    }
    if (!fg.empty()) return draw_with_replacement(fg, R, rng);
    return sample_bg(hard, easy, R, cfg_.hard_bg_ratio, rng);
}

RoiTargets ProposalTargetLayer::forward(const Rois& in, const std::vector<GtBoxes>& gt, Rng& rng) const {
    LSF_CHECK(int64_t(gt.size()) == in.batch, "ProposalTargetLayer: %zu GT frames for batch %lld", gt.size(),
              (long long)in.batch);
    const int64_t B = in.batch, M = in.num_rois, R = cfg_.roi_per_image;
    RoiTargets t;
    t.rois.batch = B;
    t.rois.num_rois = R;
    t.rois.count.assign(size_t(B), R);
    for (int64_t b = 0; b < B; ++b) {
        const GtBoxes& g = gt[size_t(b)];
        std::vector<Box3D> rois(static_cast<size_t>(M)), gts;
        for (int64_t r = 0; r < M; ++r) {
            const float* q = in.box(b, r);
            if (!std::all_of(q, q + 7, [](float v) { return std::isfinite(v); }))
                throw DivergedError(strprintf("ProposalTargetLayer: non-finite proposals (ROI %lld of frame %lld "
                                              "holds NaN/Inf)", (long long)r, (long long)b));
            rois[size_t(r)] = {q[0], q[1], q[2], q[3], q[4], q[5], q[6]};
        }
        for (int64_t k = 0; k < g.count(); ++k) {
            const float* q = g.boxes.data() + k * 7;
            gts.push_back({q[0], q[1], q[2], q[3], q[4], q[5], q[6]});
        }
        // get_max_iou_with_same_class (SAMPLE_ROI_BY_EACH_CLASS) or over all GT
        std::vector<float> max_iou(static_cast<size_t>(M), 0.f);
        std::vector<int64_t> assign(static_cast<size_t>(M), -1);
        const std::vector<double> iou = gts.empty() ? std::vector<double>() : iou_matrix(rois, gts, IouKind::k3d);
        for (int64_t r = 0; r < M; ++r)
            for (int64_t k = 0; k < g.count(); ++k) {
                if (cfg_.sample_roi_by_each_class && std::abs(g.labels[size_t(k)]) != in.labels[size_t(b * M + r)])
                    continue;
                const double v = iou[size_t(r * g.count() + k)];
                if (assign[size_t(r)] < 0 || v > max_iou[size_t(r)]) {
                    max_iou[size_t(r)] = float(v);
                    assign[size_t(r)] = k;
                }
            }
        for (int64_t r = 0; r < M; ++r)  // no same-class GT: IoU 0 with GT 0 (torch.max of zeros)
            if (assign[size_t(r)] < 0 && g.count() > 0) assign[size_t(r)] = 0;
        for (int64_t i : subsample(max_iou, rng)) {
            const float* roi = in.box(b, i);
            t.rois.boxes.insert(t.rois.boxes.end(), roi, roi + 7);
            t.rois.scores.push_back(in.scores[size_t(b * M + i)]);
            t.rois.labels.push_back(in.labels[size_t(b * M + i)]);
            const float v = max_iou[size_t(i)];
            t.ious.push_back(v);
            float gt8[8] = {0, 0, 0, 0, 0, 0, 0, 0};
            if (assign[size_t(i)] >= 0) {
                std::copy(g.boxes.begin() + assign[size_t(i)] * 7, g.boxes.begin() + assign[size_t(i)] * 7 + 7, gt8);
                gt8[7] = float(g.labels[size_t(assign[size_t(i)])]);
            }
            t.gt_of_rois.insert(t.gt_of_rois.end(), gt8, gt8 + 8);
            float can[7];
            canonical(roi, gt8, can);
            t.gt_canonical.insert(t.gt_canonical.end(), can, can + 7);
            // An ROI whose best GT is an ignored box (negative label) with IoU >= CLS_BG_THRESH, i.e. not a
            // clear background, is ignored: no regression, IoU-head label -1 (SECONDHead weights labels >= 0).
            const bool ignored = assign[size_t(i)] >= 0 && g.labels[size_t(assign[size_t(i)])] < 0 &&
                                 v >= cfg_.cls_bg_thresh;
            t.reg_valid.push_back(v > cfg_.reg_fg_thresh && !ignored);
            if (ignored) {
                t.cls_labels.push_back(-1.f);
            } else if (cfg_.cls_score_type == "raw_roi_iou") {
                t.cls_labels.push_back(v);
            } else {
                LSF_CHECK(cfg_.cls_score_type == "roi_iou", "CLS_SCORE_TYPE '%s'", cfg_.cls_score_type.c_str());
                const double fg = cfg_.cls_fg_thresh, bg = cfg_.cls_bg_thresh;
                t.cls_labels.push_back(v > fg ? 1.f : v < bg ? 0.f : float((v - bg) / (fg - bg)));
            }
        }
    }
    return t;
}

}  // namespace lsf::det
