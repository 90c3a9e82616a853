// GERA loss (gera.h). The teacher's graph, the plan and everything built from them are constants
// computed in double; the student's side is a composite of lib/ops:
//   loss = (sum((A_S log(A_S + 1e-7) - A_S) * P) - sum(A_S * M) + sum_b c_b) / B,
// with P (B, R, R) = p p^T, M = T log(A_T + 1e-7) T^T and c_b = sum A_T q q^T per frame.
#include "detectors/lsf/gera.h"

#include <cmath>
#include <limits>

#include "detectors/lsf/fca.h"
#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/ops/ops.h"

namespace lsf::det {
namespace {

constexpr double kLogEps = 1e-7;  // reference: log(a + 1e-7)

void check_edges(const Tensor& a, const char* who) {
    const Tensor v = a.to(DType::f64);
    const double* p = v.data<double>();
    for (int64_t i = 0; i < v.numel(); ++i)
        LSF_CHECK(p[i] + kLogEps > 0 && std::isfinite(p[i]),
                  "gera_loss: %s cosine edge %lld is %g: GERA needs non-negative (post-ReLU) embeddings", who,
                  (long long)i, p[i]);
}

// Per frame: P = p p^T, M = T L T^T (L = log(A_T + 1e-7)), c = sum A_T q q^T.
void frame_constants(const double* at, const std::vector<double>& t, int64_t n, double* pp, double* mm, double* c) {
    std::vector<double> p(size_t(n), 0.0), q(size_t(n), 0.0), tl(size_t(n * n), 0.0), logb(size_t(n * n));
    for (int64_t i = 0; i < n * n; ++i) logb[size_t(i)] = std::log(at[i] + kLogEps);
    for (int64_t i = 0; i < n; ++i)
        for (int64_t j = 0; j < n; ++j) {
            p[size_t(i)] += t[size_t(i * n + j)];
            q[size_t(j)] += t[size_t(i * n + j)];
        }
    for (int64_t i = 0; i < n; ++i)  // tl = T L
        for (int64_t j = 0; j < n; ++j) {
            const double tij = t[size_t(i * n + j)];
            const double* lrow = logb.data() + j * n;
            double* out = tl.data() + i * n;
            for (int64_t l = 0; l < n; ++l) out[l] += tij * lrow[l];
        }
    for (int64_t i = 0; i < n; ++i)  // M = (T L) T^T: M_ik = sum_l tl_il T_kl
        for (int64_t k = 0; k < n; ++k) {
            double s = 0;
            for (int64_t l = 0; l < n; ++l) s += tl[size_t(i * n + l)] * t[size_t(k * n + l)];
            mm[i * n + k] = s;
            pp[i * n + k] = p[size_t(i)] * p[size_t(k)];
        }
    double cs = 0;
    for (int64_t j = 0; j < n; ++j)
        for (int64_t l = 0; l < n; ++l) cs += at[j * n + l] * q[size_t(j)] * q[size_t(l)];
    *c = cs;
}

}  // namespace

Tensor cosine_graph(const Tensor& f, int64_t batch) {
    LSF_CHECK(f.dim() == 2, "cosine_graph: embeddings %s need (B * R, D)", f.str().c_str());
    const int64_t n = f.size(0), d = f.size(1);
    LSF_CHECK(batch >= 1 && n >= batch && n % batch == 0, "cosine_graph: %lld rows for batch %lld", (long long)n,
              (long long)batch);
    const int64_t r = n / batch;
    Tensor x = reshape(f, {batch, r, d});
    Tensor norm = safe_sqrt(sum(mul(x, x), {2}));  // (B, R)
    Tensor dot = matmul(x, permute(x, {0, 2, 1}));  // (B, R, R)
    Tensor den = mul(reshape(norm, {batch, r, 1}), reshape(norm, {batch, 1, r}));
    return div(dot, clamp(den, 1e-8, std::numeric_limits<double>::infinity()));
}

std::vector<double> gera_plan(const float* boxes, int64_t n, const GeraOptions& opt) {
    LSF_CHECK(opt.eps > 0 && opt.lambda >= 0, "gera_plan: needs EPS > 0 and LAMBDA >= 0 (got %g, %g)", opt.eps,
              opt.lambda);
    std::vector<double> t(size_t(n * n));
    double total = 0;
    for (int64_t i = 0; i < n; ++i)
        for (int64_t m = 0; m < n; ++m) {
            const float *a = boxes + i * 7, *b = boxes + m * 7;
            auto dist3 = [](const float* u, const float* v) {
                double s = 0;
                for (int k = 0; k < 3; ++k) s += (double(u[k]) - v[k]) * (double(u[k]) - v[k]);
                return std::sqrt(s);
            };
            double dr = double(a[6]) - b[6];
            if (opt.wrap_heading) dr = limit_period(dr, 0.5, 2 * M_PI);
            const double delta = dist3(a, b) + dist3(a + 3, b + 3) + std::abs(dr);
            const double r = (i == m ? 1.0 : 0.0) + opt.lambda / (delta + opt.eps);
            t[size_t(i * n + m)] = r;
            total += r;
        }
    if (opt.normalize_plan)
        for (double& v : t) v /= total;
    return t;
}

Tensor gera_loss(const Tensor& emb_s, const Tensor& emb_t, const Rois& rois, const GeraOptions& opt) {
    check_same_shape(emb_s, emb_t, "gera_loss");
    LSF_CHECK(emb_s.dtype() == emb_t.dtype(), "gera_loss: dtypes %s and %s differ", dtype_name(emb_s.dtype()),
              dtype_name(emb_t.dtype()));
    const int64_t B = rois.batch, R = rois.num_rois;
    LSF_CHECK(B >= 1 && R >= 1 && emb_s.dim() == 2 && emb_s.size(0) == B * R,
              "gera_loss: embeddings %s for %lld frames x %lld shared ROIs", emb_s.str().c_str(), (long long)B,
              (long long)R);
    for (size_t b = 0; b < rois.count.size(); ++b)
        LSF_CHECK(rois.count[b] == R, "gera_loss: frame %zu has %lld of %lld shared ROIs (shared ROIs have no padding)",
                  b, (long long)rois.count[b], (long long)R);
    Tensor a_s = cosine_graph(emb_s, B);  // (B, R, R)
    Tensor a_t;
    {
        NoGradGuard ng;
        a_t = cosine_graph(emb_t.detach(), B).to(DType::f64);
    }
    check_edges(a_t, "teacher");
    check_edges(a_s.detach(), "student");
    std::vector<double> pp(size_t(B * R * R)), mm(size_t(B * R * R));
    double constant = 0;
    for (int64_t b = 0; b < B; ++b) {
        const std::vector<double> t = gera_plan(rois.box(b, 0), R, opt);
        double c = 0;
        frame_constants(a_t.data<double>() + b * R * R, t, R, pp.data() + b * R * R, mm.data() + b * R * R, &c);
        constant += c;
    }
    const DType dt = emb_s.dtype();
    Tensor P = Tensor::from_vector<double>(pp, {B, R, R}), M = Tensor::from_vector<double>(mm, {B, R, R});
    if (dt != DType::f64) {
        P = P.to(dt);
        M = M.to(dt);
    }
    Tensor self = sub(mul(a_s, log(add_scalar(a_s, kLogEps))), a_s);  // a log(a + 1e-7) - a
    Tensor g = sub(sum(mul(self, P)), sum(mul(a_s, M)));
    return mul_scalar(add_scalar(g, constant), 1.0 / double(B));
}

}  // namespace lsf::det
