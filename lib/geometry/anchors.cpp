// AnchorGenerator, ResidualCoder and direction bins (see anchors.h). OpenPCDet
// anchor_generator.py, box_coder_utils.py, anchor_head_template.py.
#include "lib/geometry/anchors.h"

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"

namespace lsf {
namespace {
constexpr double kPi = 3.14159265358979323846;
}

std::vector<float> generate_anchors(const std::array<double, 6>& r, int nx, int ny,
                                    const AnchorConfig& cfg) {
    LSF_CHECK(nx >= 1 && ny >= 1, "generate_anchors: feature map %dx%d", nx, ny);
    LSF_CHECK(cfg.align_center || (nx >= 2 && ny >= 2),
              "generate_anchors: align_center false needs >= 2 cells per axis (got %dx%d)", nx, ny);
    LSF_CHECK(!cfg.sizes.empty() && !cfg.rotations.empty() && !cfg.bottom_heights.empty(),
              "generate_anchors: empty sizes, rotations or bottom heights");
    double sx, sy, ox, oy;
    if (cfg.align_center) {
        sx = (r[3] - r[0]) / nx;
        sy = (r[4] - r[1]) / ny;
        ox = sx / 2;
        oy = sy / 2;
    } else {
        sx = (r[3] - r[0]) / (nx - 1);
        sy = (r[4] - r[1]) / (ny - 1);
        ox = oy = 0;
    }
    const size_t ns = cfg.sizes.size(), nr = cfg.rotations.size(), nz = cfg.bottom_heights.size();
    std::vector<float> out(nz * ny * nx * ns * nr * 7);
    float* p = out.data();
    for (size_t iz = 0; iz < nz; ++iz)
        for (int iy = 0; iy < ny; ++iy)
            for (int ix = 0; ix < nx; ++ix)
                for (size_t is = 0; is < ns; ++is)
                    for (size_t ir = 0; ir < nr; ++ir) {
                        const auto& s = cfg.sizes[is];
                        *p++ = static_cast<float>(r[0] + ox + ix * sx);
                        *p++ = static_cast<float>(r[1] + oy + iy * sy);
                        *p++ = static_cast<float>(cfg.bottom_heights[iz] + s[2] / 2);
                        *p++ = static_cast<float>(s[0]);
                        *p++ = static_cast<float>(s[1]);
                        *p++ = static_cast<float>(s[2]);
                        *p++ = static_cast<float>(cfg.rotations[ir]);
                    }
    return out;
}

void ResidualCoder::encode(const float* boxes, const float* anchors, int n, float* out) const {
    LSF_CHECK(box_dim >= 7, "ResidualCoder: box_dim %d < 7", box_dim);
    const int cs = code_size();
    for (int i = 0; i < n; ++i) {
        const float* g = boxes + static_cast<size_t>(i) * box_dim;
        const float* a = anchors + static_cast<size_t>(i) * box_dim;
        float* o = out + static_cast<size_t>(i) * cs;
        const double dxa = std::max(a[3], 1e-5f), dya = std::max(a[4], 1e-5f),
                     dza = std::max(a[5], 1e-5f);
        const double dxg = std::max(g[3], 1e-5f), dyg = std::max(g[4], 1e-5f),
                     dzg = std::max(g[5], 1e-5f);
        const double diag = std::sqrt(dxa * dxa + dya * dya);
        o[0] = static_cast<float>((g[0] - a[0]) / diag);
        o[1] = static_cast<float>((g[1] - a[1]) / diag);
        o[2] = static_cast<float>((g[2] - a[2]) / dza);
        o[3] = static_cast<float>(std::log(dxg / dxa));
        o[4] = static_cast<float>(std::log(dyg / dya));
        o[5] = static_cast<float>(std::log(dzg / dza));
        int k = 6;
        if (encode_angle_by_sincos) {
            o[k++] = static_cast<float>(std::cos(g[6]) - std::cos(a[6]));
            o[k++] = static_cast<float>(std::sin(g[6]) - std::sin(a[6]));
        } else {
            o[k++] = g[6] - a[6];
        }
        for (int e = 7; e < box_dim; ++e) o[k++] = g[e] - a[e];
    }
}

void ResidualCoder::decode(const float* codes, const float* anchors, int n, float* out) const {
    LSF_CHECK(box_dim >= 7, "ResidualCoder: box_dim %d < 7", box_dim);
    const int cs = code_size();
    for (int i = 0; i < n; ++i) {
        const float* t = codes + static_cast<size_t>(i) * cs;
        const float* a = anchors + static_cast<size_t>(i) * box_dim;
        float* o = out + static_cast<size_t>(i) * box_dim;
        const double diag = std::sqrt(double(a[3]) * a[3] + double(a[4]) * a[4]);
        o[0] = static_cast<float>(t[0] * diag + a[0]);
        o[1] = static_cast<float>(t[1] * diag + a[1]);
        o[2] = static_cast<float>(double(t[2]) * a[5] + a[2]);
        o[3] = static_cast<float>(std::exp(double(t[3])) * a[3]);
        o[4] = static_cast<float>(std::exp(double(t[4])) * a[4]);
        o[5] = static_cast<float>(std::exp(double(t[5])) * a[5]);
        int k = 6;
        if (encode_angle_by_sincos) {
            const double c = t[6] + std::cos(a[6]), s = t[7] + std::sin(a[6]);
            o[6] = static_cast<float>(std::atan2(s, c));
            k = 8;
        } else {
            o[6] = t[6] + a[6];
            k = 7;
        }
        for (int e = 7; e < box_dim; ++e) o[e] = t[k++] + a[e];
    }
}

int direction_bin_target(double rot, double dir_offset, int num_bins) {
    LSF_CHECK(num_bins >= 1, "direction_bin_target: num_bins %d", num_bins);
    const double off = limit_period(rot - dir_offset, 0.0, 2 * kPi);
    const int bin = static_cast<int>(std::floor(off / (2 * kPi / num_bins)));
    return std::clamp(bin, 0, num_bins - 1);
}

double apply_direction_bin(double rot, int bin, double dir_offset, double dir_limit_offset,
                           int num_bins) {
    const double period = 2 * kPi / num_bins;
    return limit_period(rot - dir_offset, dir_limit_offset, period) + dir_offset + period * bin;
}

}  // namespace lsf
