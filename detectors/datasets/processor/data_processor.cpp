// process_frame: see data_processor.h.
#include "detectors/datasets/processor/data_processor.h"

#include <cmath>

#include "detectors/config/config.h"

namespace lsf::det {

sparse::VoxelConfig voxel_config(const DetectorConfig& cfg, const sparse::GridInfo& grid) {
    const DataProcessorConfig& p = voxel_processor(cfg);
    sparse::VoxelConfig v;
    v.grid = grid;
    v.max_points_per_voxel = p.max_points_per_voxel;
    v.max_voxels_train = p.max_number_of_voxels.train;
    v.max_voxels_test = p.max_number_of_voxels.test;
    return v;
}

namespace {

void keep_boxes(GtBoxes& gt, const std::vector<char>& keep) {
    GtBoxes out;
    for (int64_t i = 0; i < gt.count(); ++i)
        if (keep[size_t(i)]) {
            out.boxes.insert(out.boxes.end(), gt.boxes.begin() + i * 7, gt.boxes.begin() + i * 7 + 7);
            out.labels.push_back(gt.labels[size_t(i)]);
        }
    gt = std::move(out);
}

// mask_boxes_outside_range_numpy with min_num_corners = 1: any of the 8 corners inside the range.
bool box_in_range(const float* b, const std::vector<double>& r) {
    const double zb = b[2] - 0.5 * b[5], zt = b[2] + 0.5 * b[5];
    if (!((zb >= r[2] && zb <= r[5]) || (zt >= r[2] && zt <= r[5]))) return false;
    const double c = std::cos(b[6]), s = std::sin(b[6]);
    for (int k = 0; k < 4; ++k) {
        const double u = (k & 1 ? 0.5 : -0.5) * b[3], v = (k & 2 ? 0.5 : -0.5) * b[4];
        const double x = b[0] + u * c - v * s, y = b[1] + u * s + v * c;
        if (x >= r[0] && x <= r[3] && y >= r[1] && y <= r[4]) return true;
    }
    return false;
}

}  // namespace

void process_frame(const DetectorConfig& cfg, const sparse::VoxelConfig& voxels, bool training, Rng& rng,
                   FrameData& f) {
    const int C = f.num_point_features;
    LSF_CHECK(C >= 3 && f.points.size() % size_t(C) == 0, "process_frame: %zu floats for %d features", f.points.size(), C);
    const std::vector<double>& r = cfg.data_config.point_cloud_range;
    for (const DataProcessorConfig& p : cfg.data_config.data_processor) {
        if (p.name == "mask_boxes_outside_length" && training) {
            std::vector<char> keep(size_t(f.gt.count()));
            for (int64_t i = 0; i < f.gt.count(); ++i) {
                const float dx = f.gt.boxes[size_t(i * 7 + 3)];
                keep[size_t(i)] = dx >= p.length_range.at(0) && dx <= p.length_range.at(1);
            }
            keep_boxes(f.gt, keep);
        } else if (p.name == "mask_points_and_boxes_outside_range") {
            std::vector<float> kept;
            for (size_t i = 0; i < f.points.size(); i += size_t(C)) {
                const float x = f.points[i], y = f.points[i + 1];
                if (x >= r[0] && x <= r[3] && y >= r[1] && y <= r[4])  // OpenPCDet: >= min and <= max
                    kept.insert(kept.end(), f.points.begin() + long(i), f.points.begin() + long(i) + C);
            }
            f.points.swap(kept);
            if (training && p.remove_outside_boxes) {
                std::vector<char> keep(size_t(f.gt.count()));
                for (int64_t i = 0; i < f.gt.count(); ++i) keep[size_t(i)] = box_in_range(&f.gt.boxes[size_t(i * 7)], r);
                keep_boxes(f.gt, keep);
            }
        } else if (p.name == "shuffle_points") {
            if (!(training ? p.shuffle_enabled.train : p.shuffle_enabled.test)) continue;
            const int64_t n = int64_t(f.points.size()) / C;
            const std::vector<int64_t> perm = rng.permutation(n);
            std::vector<float> shuffled(f.points.size());
            for (int64_t i = 0; i < n; ++i)
                std::copy(f.points.begin() + perm[size_t(i)] * C, f.points.begin() + (perm[size_t(i)] + 1) * C,
                          shuffled.begin() + i * C);
            f.points.swap(shuffled);
        } else if (p.name == "transform_points_to_voxels") {
            f.voxels = sparse::voxelize(f.points.data(), int64_t(f.points.size()) / C, C, voxels, training);
        }
    }
}

}  // namespace lsf::det
