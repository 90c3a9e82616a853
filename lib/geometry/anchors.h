// Anchor generation, OpenPCDet's ResidualCoder and direction-bin targets for anchor heads.
// Follows pcdet/models/dense_heads/target_assigner/anchor_generator.py (AnchorGenerator),
// pcdet/utils/box_coder_utils.py (ResidualCoder) and anchor_head_template.py
// (get_direction_target, the heading decode of generate_predicted_boxes); docs/detectors.md.
// Boxes are (x, y, z, dx, dy, dz, heading, extra...) float rows.
#pragma once
#include <array>
#include <vector>

namespace lsf {

// One class's anchors (an ANCHOR_GENERATOR_CONFIG entry).
struct AnchorConfig {
    std::vector<std::array<double, 3>> sizes;  // anchor_sizes [dx, dy, dz]
    std::vector<double> rotations;             // anchor_rotations, e.g. {0, 1.57}
    std::vector<double> bottom_heights;        // anchor_bottom_heights (z of the box bottom)
    bool align_center = false;
};

// Anchors of one class on an nx-by-ny feature map (GridInfo's BEV map, lib/sparse/grid_info.h),
// row-major (nz, ny, nx, n_size, n_rot, 7):
// x_i = x0 + i (x1 - x0)/(nx - 1) (align_center false) or x0 + (i + 1/2)(x1 - x0)/nx (true);
// same for y; z = bottom + dz/2. Returns the flat float array; count = size() / 7.
std::vector<float> generate_anchors(const std::array<double, 6>& anchor_range, int nx, int ny,
                                    const AnchorConfig& cfg);

// OpenPCDet ResidualCoder. code_size = 7 + extra (+1 when encode_angle_by_sincos).
struct ResidualCoder {
    int box_dim = 7;  // 7 + number of extra dims (e.g. velocities), same for boxes and anchors
    bool encode_angle_by_sincos = false;

    int code_size() const { return box_dim + (encode_angle_by_sincos ? 1 : 0); }
    // boxes, anchors: (n, box_dim); out: (n, code_size). Sizes clamped >= 1e-5 before the log.
    void encode(const float* boxes, const float* anchors, int n, float* out) const;
    // codes: (n, code_size), anchors: (n, box_dim); out: (n, box_dim).
    void decode(const float* codes, const float* anchors, int n, float* out) const;
};

// Direction-bin target of a heading: floor(limit_period(rot - dir_offset, 0, 2pi) / (2pi/bins)),
// clamped to [0, bins - 1] (get_direction_target with rot = reg_target[6] + anchor[6]).
int direction_bin_target(double rot, double dir_offset = 0.78539, int num_bins = 2);
// The decoded heading given the predicted bin: limit_period(rot - dir_offset, dir_limit_offset,
// 2pi/bins) + dir_offset + (2pi/bins) * bin.
double apply_direction_bin(double rot, int bin, double dir_offset = 0.78539,
                           double dir_limit_offset = 0.0, int num_bins = 2);

}  // namespace lsf
