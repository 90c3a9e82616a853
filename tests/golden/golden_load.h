// Golden-file helpers (docs/DEVELOPING.md): the PyTorch reference recorded by tools/record_golden.py is an
// lsf3d checkpoint container (docs/checkpoint.md), read with nn::checkpoint_read; entries are looked
// up by name, and all_close compares a result with its reference element by element
// (|got - ref| <= atol + rtol |ref|, atol relative to the reference's largest magnitude), reporting
// the first mismatching elements with their multi-index, the worst error and the counts.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "nn/checkpoint.h"

namespace lsf::golden {

inline std::string golden_path(const char* file) { return std::string(LSF_SOURCE_DIR) + "/data/golden/" + file; }

class GoldenFile {
public:
    explicit GoldenFile(const std::string& path) : path_(path), data_(nn::checkpoint_read(path)) {}
    const Tensor& get(const std::string& name) const {
        const Tensor* t = data_.find_tensor(name);
        LSF_CHECK(t != nullptr, "golden file '%s' has no entry '%s' (re-record with tools/record_golden.py)",
                  path_.c_str(), name.c_str());
        return *t;
    }
    // Entries under `prefix`, in file order, with the prefix removed ("init/" -> state_dict names).
    std::vector<nn::NamedTensor> with_prefix(const std::string& prefix) const {
        std::vector<nn::NamedTensor> out;
        for (const nn::NamedTensor& t : data_.tensors)
            if (t.name.compare(0, prefix.size(), prefix) == 0) out.push_back({t.name.substr(prefix.size()), t.tensor});
        return out;
    }
    std::vector<int> ints(const std::string& name) const {
        std::vector<int> v;
        for (int64_t x : get(name).to_vector<int64_t>()) v.push_back(int(x));
        return v;
    }
    std::vector<double> doubles(const std::string& name) const { return get(name).to_vector<double>(); }
    const std::string& path() const { return path_; }

private:
    std::string path_;
    nn::CheckpointData data_;
};

// data/golden/bev_head.lsfckp, read once per test binary.
inline const GoldenFile& golden_file() {
    static const GoldenFile g(golden_path("bev_head.lsfckp"));
    return g;
}

inline std::string multi_index(const Shape& shape, int64_t flat) {
    std::vector<int64_t> idx(shape.size());
    for (size_t d = shape.size(); d-- > 0;) {
        idx[d] = flat % shape[d];
        flat /= shape[d];
    }
    std::string s = "[";
    for (size_t d = 0; d < idx.size(); ++d) s += (d ? ", " : "") + std::to_string(idx[d]);
    return s + "]";
}

// got and ref must have the same shape (reshape the reference first when only the layout name
// differs, e.g. OpenPCDet's (B, H, W, A*C) vs lsf3d's (B, N, C)); dtypes may differ.
inline ::testing::AssertionResult all_close(const std::string& what, const Tensor& got, const Tensor& ref,
                                            double rtol = 1e-4, double atol_frac = 1e-5, int show = 5) {
    if (got.shape() != ref.shape())
        return ::testing::AssertionFailure() << what << ": shape " << shape_str(got.shape()) << ", reference "
                                             << shape_str(ref.shape());
    const std::vector<double> g = got.to(DType::f64).to_vector<double>(), r = ref.to(DType::f64).to_vector<double>();
    double ref_max = 0;
    for (double v : r) ref_max = std::max(ref_max, std::abs(v));
    const double atol = atol_frac * ref_max;
    int64_t bad = 0, worst = -1;
    double worst_excess = 0;
    std::string first;
    for (size_t i = 0; i < g.size(); ++i) {
        const double err = std::abs(g[i] - r[i]), lim = atol + rtol * std::abs(r[i]);
        if (!(err <= lim)) {  // NaN fails too
            if (bad < show) {
                char line[160];
                std::snprintf(line, sizeof line, "\n    %s got %.8g ref %.8g (|diff| %.3g > %.3g)",
                              multi_index(got.shape(), int64_t(i)).c_str(), g[i], r[i], err, lim);
                first += line;
            }
            ++bad;
            if (!(err - lim <= worst_excess)) worst_excess = err - lim, worst = int64_t(i);
        }
    }
    if (bad == 0) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << what << ": " << bad << " of " << g.size() << " elements differ (rtol "
                                         << rtol << ", atol " << atol << " = " << atol_frac << " x max|ref| "
                                         << ref_max << "); worst at " << multi_index(got.shape(), worst)
                                         << "; first:" << first;
}

// The largest |got - ref| / max|ref| (for the measured-error report in the test log).
inline double max_scaled_error(const Tensor& got, const Tensor& ref) {
    const std::vector<double> g = got.to(DType::f64).to_vector<double>(), r = ref.to(DType::f64).to_vector<double>();
    double m = 0, e = 0;
    for (size_t i = 0; i < g.size(); ++i) m = std::max(m, std::abs(r[i])), e = std::max(e, std::abs(g[i] - r[i]));
    return m > 0 ? e / m : e;
}

}  // namespace lsf::golden
