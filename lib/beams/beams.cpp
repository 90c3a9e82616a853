// Beam labelling and downsampling (beams.h; docs/method.md).
#include "lib/beams/beams.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "lib/core/check.h"

namespace lsf::beams {

namespace {
constexpr double kPi = 3.14159265358979323846;

// A key in [0, 4) that orders points exactly as the azimuth phi in [0, 2 pi) of docs/method.md
// (counter-clockwise from +x), without trigonometry.
inline float pseudo_azimuth(float x, float y) {
    float s = std::fabs(x) + std::fabs(y);
    if (s == 0) return 0;
    if (y >= 0) return x >= 0 ? y / s : 1 + (-x) / s;
    return x < 0 ? 2 + (-y) / s : 3 + x / s;
}

// Scan files list each beam almost in azimuth order: insertion sort is linear there; fall back
// to std::sort when the input turns out to be far from sorted.
void sort_almost_sorted(std::vector<std::pair<float, int64_t>>* v) {
    auto& a = *v;
    size_t moves = 0, budget = 16 * a.size() + 64;
    for (size_t i = 1; i < a.size(); ++i) {
        auto x = a[i];
        size_t j = i;
        while (j > 0 && x < a[j - 1]) {
            a[j] = a[j - 1];
            --j;
            if (++moves > budget) {
                a[j] = x;
                std::sort(a.begin(), a.end());
                return;
            }
        }
        a[j] = x;
    }
}
}  // namespace

BeamMethod beam_method_from_name(const std::string& name) {
    if (name == "auto") return BeamMethod::Auto;
    if (name == "ring") return BeamMethod::Ring;
    if (name == "scan") return BeamMethod::Scan;
    if (name == "kmeans") return BeamMethod::KMeans;
    LSF_FAIL("unknown beam labelling method '%s' (auto, ring, scan, kmeans)", name.c_str());
}

const char* beam_method_name(BeamMethod m) {
    switch (m) {
        case BeamMethod::Auto:
            return "auto";
        case BeamMethod::Ring:
            return "ring";
        case BeamMethod::Scan:
            return "scan";
        case BeamMethod::KMeans:
            return "kmeans";
    }
    return "?";
}

bool scan_order_labels(const PointCloud& pc, int expected_beams, std::vector<uint8_t>* ring, std::string* why) {
    const int64_t n = pc.size();
    if (n < 2) {
        *why = "fewer than 2 points";
        return false;
    }
    std::vector<int32_t> seg(size_t(n), 0);
    std::vector<double> tan_sum(1, 0.0);
    std::vector<int64_t> count(1, 0);
    // atan2 is not needed: az < 0 <=> y < 0, and a step az[i] - az[i-1] < -pi is a step from the
    // upper to the lower half-plane turning counter-clockwise (cross product > 0), i.e. across
    // the +-180 deg line.
    int32_t s = 0;
    bool wrapped = false;
    for (int64_t i = 0; i < n; ++i) {
        const float* p = pc.point(i);
        if (i > 0) {
            const float* q = pc.point(i - 1);
            bool prev_neg = q[1] < 0, cur_neg = p[1] < 0;
            if (!prev_neg && cur_neg && double(q[0]) * p[1] - double(q[1]) * p[0] > 0) wrapped = true;
            if (wrapped && prev_neg && !cur_neg) {  // back at the forward direction: next laser
                ++s;
                wrapped = false;
                tan_sum.push_back(0.0);
                count.push_back(0);
            }
        }
        seg[size_t(i)] = s;
        double rho = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1]);
        tan_sum.back() += rho > 1e-6 ? p[2] / rho : 0.0;
        ++count.back();
    }
    int segs = s + 1;
    if (segs < 2 || (expected_beams > 0 && segs != expected_beams)) {
        *why = strprintf(
            "the scan-order split finds %d segment(s)%s; a raw, uncropped, unshuffled spinning-LiDAR "
            "file gives one per beam (FOV-cropped or shuffled file?)",
            segs, expected_beams > 0 ? strprintf(", expected %d", expected_beams).c_str() : "");
        return false;
    }
    if (segs > 256) {
        *why = strprintf("the scan-order split finds %d segments (more than 256 beams: shuffled file?)", segs);
        return false;
    }
    if (!wrapped) {
        *why = "the last scan segment does not complete a revolution (FOV-cropped file?)";
        return false;
    }
    for (int k = 1; k < segs; ++k) {
        double a = tan_sum[size_t(k - 1)] / double(count[size_t(k - 1)]),
               b = tan_sum[size_t(k)] / double(count[size_t(k)]);
        if (!(b < a)) {
            *why = strprintf(
                "scan segment %d is not below segment %d (mean elevation %.2f >= %.2f deg): the "
                "file is not in laser-by-laser order",
                k, k - 1, std::atan(b) * 180 / kPi, std::atan(a) * 180 / kPi);
            return false;
        }
    }
    ring->resize(size_t(n));
    for (int64_t i = 0; i < n; ++i) (*ring)[size_t(i)] = uint8_t(seg[size_t(i)]);
    return true;
}

std::vector<uint8_t> kmeans_elevation_labels(const PointCloud& pc, int beams) {
    const int64_t n = pc.size();
    LSF_CHECK(beams >= 1 && beams <= 256, "kmeans beams must be in [1, 256], got %d", beams);
    LSF_CHECK(n >= beams, "kmeans: %lld points cannot form %d beams", (long long)n, beams);
    std::vector<double> theta(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        const float* p = pc.point(i);
        theta[size_t(i)] = std::atan2(double(p[2]), std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1]));
    }
    std::vector<double> v = theta;
    std::sort(v.begin(), v.end());
    std::vector<double> prefix(size_t(n) + 1, 0.0);
    for (int64_t i = 0; i < n; ++i) prefix[size_t(i) + 1] = prefix[size_t(i)] + v[size_t(i)];
    const size_t K = size_t(beams);
    std::vector<double> c(K), mid(K > 0 ? K - 1 : 0);
    for (size_t j = 0; j < K; ++j) c[j] = v[size_t(std::floor((double(j) + 0.5) * double(n) / double(K)))];
    std::vector<int64_t> end(K, -1), prev_end;
    for (int it = 0; it < 300; ++it) {
        for (size_t j = 0; j + 1 < K; ++j) mid[j] = 0.5 * (c[j] + c[j + 1]);
        prev_end = end;
        for (size_t j = 0; j < K; ++j)  // cluster j = sorted values in (mid[j-1], mid[j]]; ties -> lower
            end[j] = j + 1 < K ? int64_t(std::upper_bound(v.begin(), v.end(), mid[j]) - v.begin()) : n;
        if (end == prev_end) break;
        for (size_t j = 0; j < K; ++j) {
            int64_t b = j ? end[j - 1] : 0;
            if (end[j] > b) c[j] = (prefix[size_t(end[j])] - prefix[size_t(b)]) / double(end[j] - b);
        }
        std::sort(c.begin(), c.end());
    }
    for (size_t j = 0; j + 1 < K; ++j) mid[j] = 0.5 * (c[j] + c[j + 1]);
    std::vector<uint8_t> ring(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        size_t rank = size_t(std::lower_bound(mid.begin(), mid.end(), theta[size_t(i)]) - mid.begin());
        ring[size_t(i)] = uint8_t(K - 1 - rank);
    }
    return ring;
}

// True when ring 0 is below ring `top` (nuScenes numbers its rings from the bottom; the ring
// files of this project and Waymo range-image rows number them from the top).
static bool ring_is_bottom_first(const PointCloud& pc, int top) {
    double sum[2] = {0, 0};
    int64_t cnt[2] = {0, 0};
    for (int64_t i = 0; i < pc.size(); ++i) {
        int r = pc.ring[size_t(i)], k = r == 0 ? 0 : r == top ? 1 : -1;
        if (k < 0) continue;
        const float* p = pc.point(i);
        double rho = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1]);
        sum[k] += rho > 1e-6 ? p[2] / rho : 0.0;
        ++cnt[k];
    }
    return top > 0 && cnt[0] > 0 && cnt[1] > 0 && sum[0] / double(cnt[0]) < sum[1] / double(cnt[1]);
}

BeamLabels label_beams(const PointCloud& pc, BeamMethod method, int kmeans_beams, int scan_beams) {
    BeamLabels out;
    if (method == BeamMethod::Ring || (method == BeamMethod::Auto && pc.has_ring())) {
        LSF_CHECK(pc.has_ring(), "beam method 'ring' needs a ring field (training/ring/*.bin or a 5th column)");
        LSF_CHECK(int64_t(pc.ring.size()) == pc.size(), "ring field has %zu values for %lld points", pc.ring.size(),
                  (long long)pc.size());
        out.ring = pc.ring;
        int mx = 0;
        for (uint8_t r : pc.ring) mx = std::max(mx, int(r));
        out.beams = pc.ring.empty() ? 0 : mx + 1;
        out.method = BeamMethod::Ring;
        if (ring_is_bottom_first(pc, mx))
            for (uint8_t& r : out.ring) r = uint8_t(mx - r);
        return out;
    }
    if (method == BeamMethod::Scan || method == BeamMethod::Auto) {
        std::string why;
        if (scan_order_labels(pc, scan_beams, &out.ring, &why)) {
            out.beams = int(out.ring.back()) + 1;
            out.method = BeamMethod::Scan;
            return out;
        }
        LSF_CHECK(method == BeamMethod::Auto, "beam method 'scan' does not apply: %s (use --method kmeans)",
                  why.c_str());
    }
    out.ring = kmeans_elevation_labels(pc, kmeans_beams);
    out.beams = kmeans_beams;
    out.method = BeamMethod::KMeans;
    return out;
}

PointCloud downsample_beams(const PointCloud& pc, const BeamLabels& labels, int beam_ratio, int bin_ratio,
                            DownsampleStats* stats) {
    const int64_t n = pc.size();
    const int B = labels.beams;
    LSF_CHECK(beam_ratio >= 1 && bin_ratio >= 1, "downsample: ratios must be >= 1, got %d, %d", beam_ratio, bin_ratio);
    LSF_CHECK(int64_t(labels.ring.size()) == n, "downsample: %zu beam labels for %lld points", labels.ring.size(),
              (long long)n);
    LSF_CHECK(B >= 1 && B <= 256, "downsample: beam count %d out of [1, 256]", B);
    std::vector<int> new_ring(size_t(B), -1);
    int kept = 0;
    for (int b = 0; b < B; ++b)
        if ((B - 1 - b) % beam_ratio == 0) new_ring[size_t(b)] = kept++;
    std::vector<uint8_t> keep(size_t(n), 0);
    for (int64_t i = 0; i < n; ++i) {
        int r = labels.ring[size_t(i)];
        LSF_CHECK(r < B, "downsample: beam label %d >= beam count %d at point %lld", r, B, (long long)i);
        keep[size_t(i)] = new_ring[size_t(r)] >= 0;
    }
    if (bin_ratio > 1) {  // every bin_ratio-th point of each kept beam, by azimuth in [0, 2 pi)
        std::vector<std::vector<std::pair<float, int64_t>>> per(static_cast<size_t>(B));
        for (int64_t i = 0; i < n; ++i) {
            if (!keep[size_t(i)]) continue;
            const float* p = pc.point(i);
            per[labels.ring[size_t(i)]].emplace_back(pseudo_azimuth(p[0], p[1]), i);
        }
        for (auto& beam : per) {
            sort_almost_sorted(&beam);  // (key, index): ties keep file order
            for (size_t k = 0; k < beam.size(); ++k)
                if (k % size_t(bin_ratio) != 0) keep[size_t(beam[k].second)] = 0;
        }
    }
    int64_t m = 0;
    for (uint8_t k : keep) m += k;
    PointCloud out;
    out.dim = pc.dim;
    out.data.resize(size_t(m) * size_t(pc.dim));
    out.ring.resize(size_t(m));
    const size_t d = size_t(pc.dim);
    for (int64_t i = 0, j = 0; i < n; ++i) {
        if (!keep[size_t(i)]) continue;
        std::memcpy(out.data.data() + size_t(j) * d, pc.point(i), d * sizeof(float));
        out.ring[size_t(j)] = uint8_t(new_ring[labels.ring[size_t(i)]]);
        ++j;
    }
    if (stats) *stats = {B, kept, n, m};
    return out;
}

PointCloud downsample_to(const PointCloud& pc, int target_beams, bool halve, BeamMethod method,
                         DownsampleStats* stats) {
    BeamLabels labels = label_beams(pc, method);
    LSF_CHECK(target_beams >= 1 && labels.beams % target_beams == 0,
              "downsample: %d beams found (%s), which is not a multiple of %d", labels.beams,
              beam_method_name(labels.method), target_beams);
    return downsample_beams(pc, labels, labels.beams / target_beams, halve ? 2 : 1, stats);
}

}  // namespace lsf::beams
