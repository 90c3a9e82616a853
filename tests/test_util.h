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
#include <memory>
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

// Max |t| over elements (the scale of a relative tolerance).
inline double max_abs(const Tensor& t) {
    Tensor d = t.to(DType::f64);
    double m = 0;
    for (int64_t i = 0; i < d.numel(); ++i) m = std::max(m, std::abs(d.data<double>()[i]));
    return m;
}

#define EXPECT_TENSOR_NEAR(a, b, tol) EXPECT_LE(::lsf::test::max_abs_diff((a), (b)), (tol))

// ---- the gradient-check rule (lib/ops/ops.def) ----
// GRADCHECK_TEST(op) { ... } declares the test Gradcheck.op for an op listed in ops.def with
// check `gradcheck` (a compile error otherwise). The test fails unless a gradcheck() in its body
// passed on a float64 graph that records `op`, so the name cannot promise a check it does not run.
// GRADCHECK_BY_EQUIVALENCE_TEST(op) declares GradcheckByEquivalence.op for an op listed with
// `equivalence`; it fails unless a backward through `op` ran in its body (on this thread).
// tests/op_table/test_op_table.cpp lists these tests in every test binary and compares with ops.def.

// The ops recorded in the graph that produced t (t itself included).
inline std::set<Op> ops_in_graph(const Tensor& t) {
    std::set<Op> ops;
    std::set<const Node*> seen;
    std::vector<const Node*> todo;
    if (t.defined() && t.impl().grad_fn) todo.push_back(t.impl().grad_fn.get());
    while (!todo.empty()) {
        const Node* n = todo.back();
        todo.pop_back();
        if (!seen.insert(n).second) continue;
        ops.insert(n->op);
        for (const auto& in : n->inputs)
            if (in && in->grad_fn) todo.push_back(in->grad_fn.get());
    }
    return ops;
}

// The ops of the float64 graphs whose gradcheck() passed in the running test.
inline std::set<Op>& gradchecked_in_this_test() {
    static std::set<Op> s;
    return s;
}

// The Op named by the running test (Gradcheck.<op>), or a test failure.
inline bool op_of_running_test(Op* op) {
    const char* name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    if (op_by_name(name, op)) return true;
    ADD_FAILURE() << "'" << name << "' is not an op of lib/ops/ops.def";
    return false;
}

class GradcheckFixture : public ::testing::Test {
protected:
    void SetUp() override { gradchecked_in_this_test().clear(); }
    void TearDown() override {
        Op op;
        if (!op_of_running_test(&op)) return;
        if (IsSkipped()) ADD_FAILURE() << "a float64 gradient check is never skipped (" << op_name(op) << ")";
        if (HasFailure()) return;
        EXPECT_TRUE(gradchecked_in_this_test().count(op))
            << "GRADCHECK_TEST(" << op_name(op) << ") passed no float64 gradcheck() of a graph recording "
            << op_name(op);
    }
};

class GradcheckByEquivalenceFixture : public ::testing::Test {
protected:
    void SetUp() override { profile_ = std::make_unique<BackwardProfile>(); }
    void TearDown() override {
        Op op;
        const bool named = op_of_running_test(&op);
        const int64_t calls = named ? profile_->of(op).calls : 0;
        profile_.reset();
        if (!named || IsSkipped() || HasFailure()) return;  // skipped: the fused path is not built
        EXPECT_GT(calls, 0) << "GRADCHECK_BY_EQUIVALENCE_TEST(" << op_name(op) << ") ran no backward of "
                            << op_name(op);
    }
private:
    std::unique_ptr<BackwardProfile> profile_;
};

}  // namespace lsf::test

// The suite names of the two kinds of checks (TEST_F looks the fixture up where the macro is used).
using Gradcheck = ::lsf::test::GradcheckFixture;
using GradcheckByEquivalence = ::lsf::test::GradcheckByEquivalenceFixture;
#define GRADCHECK_TEST(op)                                                                          \
    static_assert(::lsf::op_check(::lsf::Op::op) == ::lsf::OpCheck::gradcheck,                      \
                  "GRADCHECK_TEST(" #op "): ops.def lists " #op " as checked by equivalence");     \
    TEST_F(Gradcheck, op)
#define GRADCHECK_BY_EQUIVALENCE_TEST(op)                                                           \
    static_assert(::lsf::op_check(::lsf::Op::op) == ::lsf::OpCheck::equivalence,                    \
                  "GRADCHECK_BY_EQUIVALENCE_TEST(" #op "): ops.def lists " #op " as gradchecked"); \
    TEST_F(GradcheckByEquivalence, op)

namespace lsf::test {

// Check d(sum(probe * f(inputs)))/d(input) by central differences in float64. `inputs` must be f64
// leaves; each is given requires_grad. Returns true when all gradients match within tol
// (absolute + relative). Elements whose perturbation crosses a kink should be avoided by the caller.
inline void gradcheck(const std::string& op, const std::function<Tensor(const std::vector<Tensor>&)>& f,
                      std::vector<Tensor> inputs, double eps = 1e-6, double tol = 1e-6,
                      std::vector<bool> check = {}) {
    for (auto& t : inputs) t.set_requires_grad(true);
    Tensor y = f(inputs);
    ASSERT_EQ(y.dtype(), DType::f64) << op;
    const std::set<Op> recorded = ops_in_graph(y);
    Tensor probe = randn(y.shape(), 12345);
    Tensor loss = sum(mul(y, probe));
    backward(loss);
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
    gradchecked_in_this_test().insert(recorded.begin(), recorded.end());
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
