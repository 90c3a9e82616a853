// lsf_item: see lsf_data.h.
#include "detectors/lsf/lsf_data.h"

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"

namespace lsf::det {
namespace {

// Keeps the boxes of `f` with at least one point of f.points inside (OpenPCDet's point count).
void drop_empty_boxes(augment::AugFrame* f) {
    std::vector<uint8_t> keep(f->boxes.size(), 0);
    if (!f->boxes.empty()) {
        const std::vector<int32_t> owner =
            points_in_boxes(f->points.data.data(), size_t(f->points.size()), size_t(f->points.dim), f->boxes);
        for (int32_t b : owner)
            if (b >= 0) keep[size_t(b)] = 1;
    }
    augment::filter_boxes(f, keep);
}

// The views of frame i (lsf_item without the empty-frame rule), drawing from rng.
LsfItem make_item(const DetectionDataset& data, int64_t i, Rng& rng, const std::vector<CandidateDensity>& candidates,
                  bool candidate_gt_recount, bool with_teacher) {
    const std::string what = "frame " + data.frame_id(i);
    int num_beams = 0;
    augment::AugFrame full = data.load_frame(i, &num_beams);
    // One label per point (none when the crops left no point: an empty frame, replaced by lsf_item).
    LSF_CHECK(num_beams > 0 && full.points.ring.size() == size_t(full.points.size()), "%s: no beam labels (the dataset was not built from an LSF "
              "config)", what.c_str());
    const beams::BeamLabels labels{full.points.ring, num_beams, beams::BeamMethod::Ring};
    const std::vector<PointCloud> clouds = make_candidate_views(full.points, labels, candidates);
    std::vector<augment::AugFrame> views(clouds.size());
    for (size_t k = 0; k < clouds.size(); ++k) {
        views[k].points = clouds[k];
        views[k].boxes = full.boxes;
        views[k].names = full.names;
        const bool is_full = candidates[k].beams == num_beams && !candidates[k].halve;
        if (candidate_gt_recount && !is_full) drop_empty_boxes(&views[k]);
    }
    LsfItem item;
    item.global = augment_views_synced(data.global_augmentation(), rng, &full, &views);
    for (size_t k = 0; k < views.size(); ++k)
        item.candidates.push_back(data.finish_frame(std::move(views[k]), rng, what + " view " + candidates[k].name));
    if (with_teacher) item.teacher = data.finish_frame(std::move(full), rng, what + " (teacher)");
    return item;
}

}  // namespace

LsfItem lsf_item(const DetectionDataset& data, int64_t i, uint64_t seed, int64_t epoch,
                 const std::vector<CandidateDensity>& candidates, bool candidate_gt_recount, bool with_teacher) {
    LSF_CHECK(!data.gt_sampling(), "LSF training: gt_sampling is not supported with candidate views; disable it "
              "(DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST: ['gt_sampling'])");
    Rng rng = DetectionDataset::item_rng(i, seed, epoch);
    auto make = [&](int64_t j, Rng& r) { return make_item(data, j, r, candidates, candidate_gt_recount, with_teacher); };
    auto empty = [with_teacher](const LsfItem& it) {
        for (const FrameData& f : it.candidates)
            if (f.voxels.num_voxels == 0) return true;
        return with_teacher && it.teacher.voxels.num_voxels == 0;
    };
    return data.replace_empty(i, rng, make, empty);
}

}  // namespace lsf::det
