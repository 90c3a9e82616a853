// Scaling helpers of the `lsf bench sparse --sweep` / `lsf bench detector --sweep` voxel-count
// sweeps and `--threads-scaling` (docs/performance.md): median and range of repeated timings, the
// least-squares power law time = a * voxels^b fitted in log-log space, and the point sets of a
// sweep (a frame thinned by random subsampling, or several copies of it rotated about z and merged
// for the dense end). Header-only so that tests/apps can check it without the `lsf` program.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace lsf::bench {

// Median (upper median for an even count, as median_of) and range of a list of timings.
struct Spread {
    double median = 0, min = 0, max = 0;
    int n = 0;
};
inline Spread spread_of(std::vector<double> v) {
    Spread s;
    s.n = int(v.size());
    if (v.empty()) return s;
    std::sort(v.begin(), v.end());
    s.median = v[v.size() / 2];
    s.min = v.front();
    s.max = v.back();
    return s;
}

// y = a * x^b by ordinary least squares on (log x, log y); r2 of the log-log fit. Points with
// x <= 0 or y <= 0 are skipped; fewer than 2 usable points (or one distinct x) give ok = false.
struct PowerFit {
    double a = 0, b = 0, r2 = 0;
    int n = 0;
    bool ok = false;
};
inline PowerFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y) {
    PowerFit f;
    double sx = 0, sy = 0;
    std::vector<double> lx, ly;
    for (size_t i = 0; i < x.size() && i < y.size(); ++i)
        if (x[i] > 0 && y[i] > 0) lx.push_back(std::log(x[i])), ly.push_back(std::log(y[i]));
    f.n = int(lx.size());
    if (f.n < 2) return f;
    for (int i = 0; i < f.n; ++i) sx += lx[size_t(i)], sy += ly[size_t(i)];
    const double mx = sx / f.n, my = sy / f.n;
    double sxx = 0, sxy = 0, syy = 0;
    for (int i = 0; i < f.n; ++i) {
        const double dx = lx[size_t(i)] - mx, dy = ly[size_t(i)] - my;
        sxx += dx * dx, sxy += dx * dy, syy += dy * dy;
    }
    if (sxx <= 0) return f;
    f.b = sxy / sxx;
    f.a = std::exp(my - f.b * mx);
    f.r2 = syy > 0 ? sxy * sxy / (sxx * syy) : 1.0;
    f.ok = true;
    return f;
}

// One sweep point's cloud from `pts` ((n, 4) x y z intensity): `merged` copies rotated about z by
// 2 pi f / merged + 0.37 f radians (f = 0 .. merged-1), each point kept with probability `keep`
// (seeded: the same input gives the same cloud).
inline std::vector<float> sweep_cloud(const std::vector<float>& pts, int merged, double keep, uint32_t seed = 11) {
    std::vector<float> out;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    const size_t n = pts.size() / 4;
    for (int f = 0; f < merged; ++f) {
        const float a = 6.2831853f * float(f) / float(merged) + 0.37f * float(f), ca = std::cos(a), sa = std::sin(a);
        for (size_t i = 0; i < n; ++i) {
            if (u(rng) >= keep) continue;
            const float* p = &pts[4 * i];
            out.insert(out.end(), {ca * p[0] - sa * p[1], sa * p[0] + ca * p[1], p[2], p[3]});
        }
    }
    return out;
}

// The sweep's target voxel counts, 5 k to 150 k (the first `points` of them; 0 = all), and the
// (merged, keep) step that aims at a target from the voxel count of the whole frame, n_full: thin
// the frame when the target is below it, else merge ceil(target / n_full) rotated copies, thinned
// to the rest. Voxels grow slower than points (several points share a voxel), so the counts
// reached are measured and reported, not assumed.
struct SweepStep {
    int merged;
    double keep;
};
inline std::vector<double> sweep_targets(int points) {
    std::vector<double> t = {5e3, 1e4, 2e4, 4e4, 8e4, 1.5e5};
    if (points > 0 && points < int(t.size())) t.resize(size_t(points));
    return t;
}
inline SweepStep sweep_step(double target, double n_full) {
    if (n_full <= 0) return {1, 1.0};
    if (target <= n_full) return {1, target / n_full};
    const int merged = int(std::ceil(target / n_full));
    return {merged, std::min(1.0, target / (merged * n_full))};
}

}  // namespace lsf::bench
