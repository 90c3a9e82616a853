// OGA loss (oga.h). Per frame: match, gather the matched rows, normalise, reweight, then the three
// terms; the teacher's graph quantities are constants computed in double.
#include "detectors/dts/oga.h"

#include <cmath>
#include <limits>

#include "detectors/lsf/fca.h"
#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "lib/ops/ops.h"

namespace lsf::det {
namespace {

constexpr double kEdgeWeights[7] = {1, 1, 1, 5, 5, 5, 20};  // x y z dx dy dz heading (DTS)
constexpr double kNormEps = 1e-12;                            // torch.nn.functional.normalize

std::vector<Box3D> to_boxes(const std::vector<float>& b) {
    LSF_CHECK(b.size() % 7 == 0, "OGA: %zu box values, not (N, 7)", b.size());
    std::vector<Box3D> out(b.size() / 7);
    for (size_t i = 0; i < out.size(); ++i) {
        const float* p = b.data() + i * 7;
        out[i] = Box3D{p[0], p[1], p[2], p[3], p[4], p[5], p[6]};
    }
    return out;
}

std::vector<float> rows(const std::vector<float>& v, const std::vector<int64_t>& idx, int width) {
    std::vector<float> out;
    out.reserve(idx.size() * size_t(width));
    for (int64_t i : idx) out.insert(out.end(), v.begin() + i * width, v.begin() + (i + 1) * width);
    return out;
}

// F.normalize(f, dim=1), then each row times its score (GRAPH_MATRIX_REWEIGHT).
Tensor normalise(const Tensor& f, const std::vector<float>& scores, bool reweight) {
    const int64_t n = f.size(0);
    Tensor norm = clamp(safe_sqrt(sum(mul(f, f), {1}, true)), kNormEps, std::numeric_limits<double>::infinity());
    Tensor out = div(f, norm);
    if (!reweight) return out;
    std::vector<double> s(scores.begin(), scores.end());
    return mul(out, Tensor::from_vector<double>(s, {n, 1}).to(f.dtype()));
}

}  // namespace

std::vector<std::pair<int64_t, int64_t>> oga_match(const std::vector<float>& student_boxes,
                                                   const std::vector<float>& teacher_boxes, double thresh) {
    const std::vector<Box3D> a = to_boxes(student_boxes), b = to_boxes(teacher_boxes);
    std::vector<std::pair<int64_t, int64_t>> pairs;
    if (a.empty() || b.empty()) return pairs;
    const std::vector<double> iou = iou_matrix(a, b, IouKind::k3d);
    for (size_t i = 0; i < a.size(); ++i) {
        size_t best = 0;
        for (size_t j = 1; j < b.size(); ++j)
            if (iou[i * b.size() + j] > iou[i * b.size() + best]) best = j;  // torch.max: the first maximum
        if (iou[i * b.size() + best] >= thresh) pairs.push_back({int64_t(i), int64_t(best)});
    }
    return pairs;
}

std::vector<double> box_graph(const std::vector<float>& boxes, double temperature) {
    LSF_CHECK(boxes.size() % 7 == 0 && temperature > 0, "box_graph: %zu values, temperature %g", boxes.size(),
              temperature);
    const size_t n = boxes.size() / 7;
    std::vector<double> a(n * n);
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j) {
            double d = 0;
            for (int k = 0; k < 7; ++k) {
                const double x = double(boxes[i * 7 + size_t(k)]) - double(boxes[j * 7 + size_t(k)]);
                d += kEdgeWeights[k] * x * x;
            }
            a[i * n + j] = std::exp(-d / (temperature * temperature));
        }
    return a;
}

OgaTerms oga_loss(const std::vector<OgaObjects>& student, const std::vector<OgaObjects>& teacher,
                  const OgaOptions& opt) {
    LSF_CHECK(!student.empty() && student.size() == teacher.size(), "oga_loss: %zu student and %zu teacher frames",
              student.size(), teacher.size());
    const double batch = double(student.size());
    OgaTerms t;
    Tensor glr, obj;  // sums over the frames (undefined until a frame matched)
    for (size_t f = 0; f < student.size(); ++f) {
        const OgaObjects &s = student[f], &q = teacher[f];
        const int64_t ns = int64_t(s.scores.size()), nt = int64_t(q.scores.size());
        LSF_CHECK(int64_t(s.boxes.size()) == ns * 7 && int64_t(q.boxes.size()) == nt * 7, "oga_loss: frame %zu: boxes "
                  "and scores disagree", f);
        if (ns == 0 || nt == 0) continue;
        LSF_CHECK(s.features.dim() == 2 && q.features.dim() == 2 && s.features.size(0) == ns &&
                  q.features.size(0) == nt && s.features.size(1) == q.features.size(1) &&
                  s.features.dtype() == q.features.dtype(), "oga_loss: frame %zu: features %s and %s for %lld and "
                  "%lld proposals", f, s.features.str().c_str(), q.features.str().c_str(), (long long)ns, (long long)nt);
        const auto pairs = oga_match(s.boxes, q.boxes, opt.match_iou);
        if (pairs.empty()) continue;
        const int64_t n = int64_t(pairs.size());
        t.matched += n;
        std::vector<int64_t> ia, ib;
        for (const auto& [i, j] : pairs) ia.push_back(i), ib.push_back(j);
        const Tensor fa = normalise(index_select(s.features, 0, Tensor::from_vector<int64_t>(ia, {n})),
                                    rows(s.scores, ia, 1), opt.reweight);
        const Tensor fb = normalise(index_select(q.features.detach(), 0, Tensor::from_vector<int64_t>(ib, {n})),
                                    rows(q.scores, ib, 1), opt.reweight);
        const std::vector<double> aa = box_graph(rows(s.boxes, ia, 7), opt.temperature);
        const std::vector<double> ab = box_graph(rows(q.boxes, ib, 7), opt.temperature);
        double fro = 0;
        for (size_t k = 0; k < aa.size(); ++k) fro += (aa[k] - ab[k]) * (aa[k] - ab[k]);
        t.inter_graph += std::sqrt(fro);
        // sum_ij A_ij <f_i, f_j> = trace(F^T A F), DTS's GLR
        const Tensor a_s = Tensor::from_vector<double>(aa, {n, n}).to(fa.dtype());
        const Tensor glr_s = sum(mul(a_s, matmul(fa, transpose2d(fa))));
        const Tensor fb64 = fb.to(DType::f64);
        const double* pb = fb64.data<double>();
        const int64_t c = fb64.size(1);
        double glr_t = 0;
        for (int64_t i = 0; i < n; ++i)
            for (int64_t j = 0; j < n; ++j) {
                double dot = 0;
                for (int64_t k = 0; k < c; ++k) dot += pb[i * c + k] * pb[j * c + k];
                glr_t += ab[size_t(i * n + j)] * dot;
            }
        const Tensor g = mul_scalar(abs(add_scalar(glr_s, -glr_t)), 1.0 / double(n * n));
        const Tensor o = mean(exp(neg(sum(mul(fa, fb), {1}))));
        glr = glr.defined() ? add(glr, g) : g;
        obj = obj.defined() ? add(obj, o) : o;
    }
    t.inter_graph /= batch;
    if (t.inter_graph == 0 || !glr.defined()) {  // DTS: `if inter_graph_loss == 0: return 0`
        t.loss = Tensor::scalar<float>(0.f);
        return t;
    }
    glr = mul_scalar(glr, 1.0 / batch);
    obj = mul_scalar(obj, 1.0 / batch);
    t.glr = glr.item();
    t.object = obj.item();
    const double g = opt.glr_weight;  // DTS: gamma = 1 - GLR_loss_weight; inter * gamma + GLR * (1 - gamma)
    t.loss = add(add_scalar(mul_scalar(glr, g * opt.inter_graph_weight), (1 - g) * opt.inter_graph_weight * t.inter_graph),
                 mul_scalar(obj, opt.object_weight));
    return t;
}

}  // namespace lsf::det
