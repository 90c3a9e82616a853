// Shared test helpers: random tensors, closeness checks, error_of, a thread-count comparison and the
// float64 central-difference gradient check every primitive goes through (ggml's test-backend-ops
// grad mode).
#pragma once
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cmath>
#include <cstdlib>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "lib/core/check.h"
#include "lib/ops/ops.h"

namespace lsf::test {

inline Tensor randn(const Shape& shape, uint64_t seed, DType dt = DType::f64, double scale = 1.0) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> nd(0.0, scale);
    Tensor t = Tensor::empty(shape, dt);
    for (int64_t i = 0; i < t.numel(); ++i) {
        if (dt == DType::f64) t.data<double>()[i] = nd(rng);
        else t.data<float>()[i] = float(nd(rng));
    }
    return t;
}

// Max |a - b| over elements, both converted to double.
inline double max_abs_diff(const Tensor& a, const Tensor& b) {
    EXPECT_EQ(a.shape(), b.shape());
    Tensor x = a.to(DType::f64), y = b.to(DType::f64);
    double m = 0;
    for (int64_t i = 0; i < x.numel(); ++i) m = std::max(m, std::abs(x.data<double>()[i] - y.data<double>()[i]));
    return m;
}

#define EXPECT_TENSOR_NEAR(a, b, tol) EXPECT_LE(::lsf::test::max_abs_diff((a), (b)), (tol))

// Names of ops that have a gradient check (tests/core/test_op_table.cpp compares with ops.def).
// Registered at static-initialisation time, so the table test sees every case even when ctest runs
// each test in its own process.
inline std::set<std::string>& gradchecked_ops() {
    static std::set<std::string> s;
    return s;
}
// GRADCHECK_TEST(op) { ... } declares TEST(Gradcheck, op) and registers `op` as covered.
#define GRADCHECK_TEST(op)                                                                   \
    static const bool lsf_gradcheck_registered_##op = (::lsf::test::gradchecked_ops().insert(#op), true); \
    TEST(Gradcheck, op)

// Check d(sum(probe * f(inputs)))/d(input) by central differences in float64. `inputs` must be f64
// leaves; each is given requires_grad. Returns true when all gradients match within tol
// (absolute + relative). Elements whose perturbation crosses a kink should be avoided by the caller.
inline void gradcheck(const std::string& op, const std::function<Tensor(const std::vector<Tensor>&)>& f,
                      std::vector<Tensor> inputs, double eps = 1e-6, double tol = 1e-6,
                      std::vector<bool> check = {}) {
    for (auto& t : inputs) t.set_requires_grad(true);
    Tensor y = f(inputs);
    ASSERT_EQ(y.dtype(), DType::f64) << op;
    Tensor probe = randn(y.shape(), 12345);
    Tensor loss = sum(mul(y, probe));
    loss.backward();
    NoGradGuard ng;
    for (size_t k = 0; k < inputs.size(); ++k) {
        if (!check.empty() && !check[k]) continue;
        Tensor x = inputs[k];
        ASSERT_TRUE(x.grad().defined()) << op << ": no gradient for input " << k;
        double* p = x.data<double>();
        const double* g = x.grad().data<double>();
        for (int64_t i = 0; i < x.numel(); ++i) {
            double old = p[i];
            p[i] = old + eps;
            double lp = sum(mul(f(inputs), probe)).item();
            p[i] = old - eps;
            double lm = sum(mul(f(inputs), probe)).item();
            p[i] = old;
            double num = (lp - lm) / (2 * eps);
            ASSERT_NEAR(g[i], num, tol * (1 + std::abs(num))) << op << ": input " << k << " element " << i;
        }
    }
}

// The real-data folder (../shared/data/real), or "" when absent.
inline std::string real_data_dir() {
    const char* env = std::getenv("LSF_REAL_DATA_DIR");
    std::string d = env ? env : LSF_REAL_DATA_DIR;
    FILE* f = std::fopen((d + "/README.md").c_str(), "r");
    if (!f) return "";
    std::fclose(f);
    return d;
}

// The message of the lsf::Error thrown by f ("" when nothing is thrown).
template <class F> std::string error_of(F f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

#ifdef _OPENMP
// The f32 values of the tensors run() returns, concatenated: {with the default OpenMP team, with 1
// thread} (the count is restored). A test of thread-count independence expects the two equal.
template <class F> std::pair<std::vector<float>, std::vector<float>> on_default_and_one_thread(F run) {
    auto values = [&run] {
        std::vector<float> out;
        for (const Tensor& t : run()) {
            const std::vector<float> v = t.to_vector<float>();
            out.insert(out.end(), v.begin(), v.end());
        }
        return out;
    };
    std::pair<std::vector<float>, std::vector<float>> r;
    r.first = values();
    const int n = omp_get_max_threads();
    omp_set_num_threads(1);
    r.second = values();
    omp_set_num_threads(n);
    return r;
}
#endif

}  // namespace lsf::test
