// PVRCNNHead: see pvrcnn_head.h.
#include "detectors/roi_heads/pvrcnn_head.h"

#include <algorithm>
#include <cmath>

#include "detectors/model_utils/pointwise_conv1d.h"
#include "lib/geometry/anchors.h"
#include "lib/ops/ops.h"
#include "nn/init.h"

namespace lsf::det {
namespace {

// make_fc_layers / the shared FC: Conv1d k1 (no bias) + BN1d + ReLU per width, Dropout after the
// first (make_fc_layers: DP_RATIO >= 0 and k == 0) or between (shared FC: DP_RATIO > 0, not after the
// last); make_fc_layers ends in a Conv1d with bias to `out` channels.
std::shared_ptr<nn::FusedSequential> fc_stack(const std::string& label, int64_t c, const std::vector<int>& widths,
                                              double dp, bool shared, int64_t out, Rng& rng) {
    auto s = std::make_shared<nn::FusedSequential>(label);
    for (size_t k = 0; k < widths.size(); ++k) {
        s->add(std::make_shared<PointwiseConv1d>(c, widths[k], false, rng));
        s->add(std::make_shared<nn::BatchNorm1d>(widths[k], 1e-5, 0.1));
        s->add(std::make_shared<nn::ReLU>());
        c = widths[k];
        const bool drop = shared ? (k + 1 != widths.size() && dp > 0) : (dp >= 0 && k == 0);
        if (drop) s->add(std::make_shared<nn::Dropout>(dp, rng.next_u64()));
    }
    if (!shared) s->add(std::make_shared<PointwiseConv1d>(c, out, true, rng));
    return s;
}

Tensor constant(const std::vector<double>& v, const Shape& shape, DType dtype) {
    return Tensor::from_vector<double>(v, shape).to(dtype);
}

// boxes_to_corners_3d: boxes (N, 7) -> (N, 8, 3), corners (+-dx/2, +-dy/2, +-dz/2) in OpenPCDet's
// order, rotated about z by the heading, moved to the centre. Differentiable in boxes.
Tensor boxes_to_corners(const Tensor& boxes) {
    const int64_t n = boxes.size(0);
    static const double kTemplate[8][3] = {{1, 1, -1}, {1, -1, -1}, {-1, -1, -1}, {-1, 1, -1},
                                           {1, 1, 1},  {1, -1, 1},  {-1, -1, 1},  {-1, 1, 1}};
    std::vector<double> tx, ty, tz;
    for (const auto& c : kTemplate) tx.push_back(c[0] / 2), ty.push_back(c[1] / 2), tz.push_back(c[2] / 2);
    const DType dt = boxes.dtype();
    auto col = [&](int64_t k) { return slice(boxes, 1, k, k + 1); };  // (N, 1)
    const Tensor lx = col(3) * constant(tx, {1, 8}, dt), ly = col(4) * constant(ty, {1, 8}, dt),
                 lz = col(5) * constant(tz, {1, 8}, dt);  // (N, 8)
    const Tensor c = cos(col(6)), s = sin(col(6));
    const Tensor x = lx * c - ly * s + col(0), y = lx * s + ly * c + col(1), z = lz + col(2);
    return concat({reshape(x, {n, 8, 1}), reshape(y, {n, 8, 1}), reshape(z, {n, 8, 1})}, 2);
}

}  // namespace

std::vector<float> roi_grid_points(const float* boxes, int64_t n, int G) {
    const int64_t P = int64_t(G) * G * G;
    std::vector<float> out(size_t(n * P * 3));
    for (int64_t r = 0; r < n; ++r) {
        const float* b = boxes + r * 7;
        const float c = std::cos(b[6]), s = std::sin(b[6]);
        for (int64_t p = 0; p < P; ++p) {
            const int64_t idx[3] = {p / (G * G), (p / G) % G, p % G};
            float local[3];
            for (int a = 0; a < 3; ++a) local[a] = (float(idx[a]) + 0.5f) / float(G) * b[3 + a] - b[3 + a] / 2.f;
            float* o = out.data() + (r * P + p) * 3;
            o[0] = local[0] * c + local[1] * -s + b[0];  // rotate_points_along_z: points @ [[c, s], [-s, c]]
            o[1] = local[0] * s + local[1] * c + b[1];
            o[2] = local[2] + b[2];
        }
    }
    return out;
}

void split_point_coords(const Tensor& pc, int64_t batch, Tensor* xyz, std::vector<int64_t>* cnt) {
    LSF_CHECK(pc.dim() == 2 && pc.size(1) == 4, "PVRCNNHead: point_coords must be (N, 4), got %s", pc.str().c_str());
    const Tensor p = pc.dtype() == DType::f32 ? pc : pc.to(DType::f32);
    const int64_t N = p.size(0);
    const float* d = p.data<float>();
    *xyz = Tensor::empty({N, 3}, DType::f32);
    float* x = xyz->data<float>();
    cnt->assign(size_t(batch), 0);
    int64_t prev = 0;
    for (int64_t i = 0; i < N; ++i) {
        const float bf = d[i * 4];
        const int64_t b = int64_t(bf);
        LSF_CHECK(float(b) == bf && b >= prev && b < batch,
                  "PVRCNNHead: point_coords row %lld has batch index %g (frames must be stacked in order, < %lld)",
                  (long long)i, double(bf), (long long)batch);
        prev = b;
        (*cnt)[size_t(b)] += 1;
        for (int a = 0; a < 3; ++a) x[i * 3 + a] = d[i * 4 + 1 + a];
    }
}

Tensor flatten_roi_grid(const Tensor& pooled, int64_t P) {
    LSF_CHECK(pooled.dim() == 2 && pooled.size(0) % P == 0, "flatten_roi_grid: %s is not (n * %lld, C)",
              pooled.str().c_str(), (long long)P);
    const int64_t n = pooled.size(0) / P, C = pooled.size(1);
    return reshape(permute(reshape(pooled, {n, P, C}), {0, 2, 1}), {n, C * P});
}

Tensor get_corner_loss_lidar(const Tensor& pred, const Tensor& gt) {
    LSF_CHECK(pred.dim() == 2 && pred.size(1) == 7 && gt.shape() == pred.shape(),
              "get_corner_loss_lidar: pred %s and gt %s must both be (N, 7)", pred.str().c_str(), gt.str().c_str());
    const int64_t n = pred.size(0);
    Tensor gt_corners, gt_flip_corners;
    {
        NoGradGuard ng;
        const Tensor g = gt.detach();
        gt_corners = boxes_to_corners(g);
        gt_flip_corners = boxes_to_corners(concat({slice(g, 1, 0, 6), slice(g, 1, 6, 7) + M_PI}, 1));
    }
    const Tensor pc = boxes_to_corners(pred);
    auto dist = [&](const Tensor& g) { return reshape(sqrt(sum((pc - g) * (pc - g), {2})), {n, 8, 1}); };
    const Tensor d = neg(max(concat({neg(dist(gt_corners)), neg(dist(gt_flip_corners))}, 2), 2));  // (N, 8) min
    const Tensor l = smooth_l1(d, Tensor::zeros(d.shape(), d.dtype()), 1.0);
    return mean(l, {1});
}

Tensor decode_roi_boxes(const Tensor& codes, const std::vector<float>& rois) {
    const int64_t n = codes.size(0);
    LSF_CHECK(codes.dim() == 2 && codes.size(1) == 7 && int64_t(rois.size()) == n * 7,
              "decode_roi_boxes: codes %s and %zu ROI values", codes.str().c_str(), rois.size());
    const size_t N = size_t(n);
    std::vector<double> diag(N), dxa(N), dya(N), dza(N), ry(N), c(N), s(N), cx(N), cy(N), cz(N);
    for (int64_t i = 0; i < n; ++i) {
        const float* r = rois.data() + i * 7;
        dxa[size_t(i)] = r[3], dya[size_t(i)] = r[4], dza[size_t(i)] = r[5], ry[size_t(i)] = r[6];
        diag[size_t(i)] = std::sqrt(double(r[3]) * r[3] + double(r[4]) * r[4]);
        c[size_t(i)] = std::cos(double(r[6])), s[size_t(i)] = std::sin(double(r[6]));
        cx[size_t(i)] = r[0], cy[size_t(i)] = r[1], cz[size_t(i)] = r[2];
    }
    const DType dt = codes.dtype();
    auto k = [&](const std::vector<double>& v) { return constant(v, {n, 1}, dt); };
    auto col = [&](int64_t j) { return slice(codes, 1, j, j + 1); };
    const Tensor xg = col(0) * k(diag), yg = col(1) * k(diag), zg = col(2) * k(dza);  // anchor centre 0
    const Tensor x = xg * k(c) - yg * k(s) + k(cx), y = xg * k(s) + yg * k(c) + k(cy), z = zg + k(cz);
    return concat({x, y, z, exp(col(3)) * k(dxa), exp(col(4)) * k(dya), exp(col(5)) * k(dza), col(6) + k(ry)}, 1);
}

PVRCNNHead::PVRCNNHead(const RoiHeadConfig& cfg, int64_t input_channels, Rng& rng)
    : RoIHeadTemplate("PVRCNNHead", cfg), input_channels_(input_channels) {
    const RoiGridPoolConfig& p = cfg.roi_grid_pool;
    LSF_CHECK(input_channels > 0, "PVRCNNHead: input_channels %lld", (long long)input_channels);
    LSF_CHECK(p.name == "StackSAModuleMSG" && p.pool_method == "max_pool",
              "PVRCNNHead: ROI_GRID_POOL NAME %s / POOL_METHOD %s (only StackSAModuleMSG with max_pool)", p.name.c_str(),
              p.pool_method.c_str());
    LSF_CHECK(cfg.class_agnostic, "PVRCNNHead: CLASS_AGNOSTIC False is not implemented");
    std::vector<std::vector<int>> mlps = p.mlps;
    for (auto& m : mlps) m.insert(m.begin(), int(input_channels));  // build_local_aggregation_module
    roi_grid_pool_layer_ = register_module("roi_grid_pool_layer",
                                           std::make_shared<StackSAModuleMSG>(p.pool_radius, p.nsample, mlps, rng));
    const int64_t G = p.grid_size;
    const int64_t pre = G * G * G * roi_grid_pool_layer_->out_channels();
    shared_fc_layer_ = register_module(
        "shared_fc_layer", fc_stack("PVRCNNHead.shared_fc_layer", pre, cfg.shared_fc, cfg.dp_ratio, true, 0, rng));
    const int64_t c = cfg.shared_fc.back();
    cls_layers_ = register_module("cls_layers", fc_stack("PVRCNNHead.cls_layers", c, cfg.cls_fc, cfg.dp_ratio, false, 1, rng));
    reg_layers_ = register_module("reg_layers", fc_stack("PVRCNNHead.reg_layers", c, cfg.reg_fc, cfg.dp_ratio, false, 7, rng));
    for (auto& [name, m] : named_modules()) {  // init_weights('xavier'): every Conv1d and Conv2d
        if (auto* conv = dynamic_cast<PointwiseConv1d*>(m)) {
            nn::xavier_normal_(conv->weight, 1.0, rng);
            if (conv->bias.defined()) nn::constant_(conv->bias, 0.0);
        } else if (auto* conv2 = dynamic_cast<nn::Conv2d*>(m)) {
            nn::xavier_normal_(conv2->weight, 1.0, rng);
        }
    }
    auto& last = dynamic_cast<PointwiseConv1d&>((*reg_layers_)[reg_layers_->size() - 1]);
    nn::normal_(last.weight, 0.0, 0.001, rng);
}

Tensor PVRCNNHead::roi_grid_pool(const Tensor& point_coords, const Tensor& point_features, const Rois& rois) {
    LSF_CHECK(point_features.dim() == 2 && point_features.size(0) == point_coords.size(0) &&
                  point_features.size(1) == input_channels_,
              "PVRCNNHead: point_features %s must be (N, %lld) with N = %lld", point_features.str().c_str(),
              (long long)input_channels_, (long long)point_coords.size(0));
    LSF_CHECK(int64_t(rois.boxes.size()) == rois.batch * rois.num_rois * 7 && rois.num_rois > 0,
              "PVRCNNHead: %zu ROI values for (%lld, %lld) ROIs", rois.boxes.size(), (long long)rois.batch,
              (long long)rois.num_rois);
    Tensor xyz;
    std::vector<int64_t> xyz_cnt;
    split_point_coords(point_coords, rois.batch, &xyz, &xyz_cnt);
    const int G = cfg_.roi_grid_pool.grid_size;
    const int64_t P = int64_t(G) * G * G, n = rois.batch * rois.num_rois;
    const Tensor centres = Tensor::from_vector<float>(roi_grid_points(rois.boxes.data(), n, G), {n * P, 3});
    const std::vector<int64_t> centre_cnt(size_t(rois.batch), rois.num_rois * P);
    const Tensor pooled = roi_grid_pool_layer_->forward(xyz, xyz_cnt, centres, centre_cnt, point_features,
                                                        roi_chunk_ * P);  // (n * P, C_sa)
    return flatten_roi_grid(pooled, P);
}

Tensor PVRCNNHead::embed(const Tensor& pooled_flat) { return shared_fc_layer_->forward(pooled_flat); }
Tensor PVRCNNHead::cls(const Tensor& e) { return cls_layers_->forward(e); }
Tensor PVRCNNHead::reg(const Tensor& e) { return reg_layers_->forward(e); }

PVRCNNHeadOutput PVRCNNHead::forward(const Tensor& point_coords, const Tensor& point_features, const Rois& rois) {
    PVRCNNHeadOutput o;
    o.rois = rois;
    o.pooled_features = roi_grid_pool(point_coords, point_features, rois);
    o.shared_features = embed(o.pooled_features);
    o.rcnn_cls = cls(o.shared_features);
    o.rcnn_reg = reg(o.shared_features);
    return o;
}

PVRCNNHeadLoss PVRCNNHead::loss(const PVRCNNHeadOutput& out, const RoiTargets& t) const {
    const RoiLossConfig& lc = cfg_.loss_config;
    LSF_CHECK(lc.cls_loss == "BinaryCrossEntropy" && lc.reg_loss == "smooth-l1",
              "PVRCNNHead: CLS_LOSS %s / REG_LOSS %s not implemented (BinaryCrossEntropy, smooth-l1)",
              lc.cls_loss.c_str(), lc.reg_loss.c_str());
    const int64_t n = out.rcnn_cls.size(0);
    LSF_CHECK(int64_t(t.cls_labels.size()) == n && int64_t(t.reg_valid.size()) == n &&
                  int64_t(t.gt_canonical.size()) == n * 7 && int64_t(t.gt_of_rois.size()) == n * 8 &&
                  int64_t(out.rois.boxes.size()) == n * 7,
              "PVRCNNHead loss: targets do not match %lld ROIs", (long long)n);
    PVRCNNHeadLoss l;
    // get_box_cls_layer_loss: BCE(sigmoid(cls), label), mean over labels >= 0.
    std::vector<float> labels(t.cls_labels), valid(labels.size());
    double n_valid = 0;
    for (int64_t i = 0; i < n; ++i) {
        n_valid += valid[size_t(i)] = labels[size_t(i)] >= 0 ? 1.f : 0.f;
        labels[size_t(i)] = std::max(labels[size_t(i)], 0.f);
    }
    const Tensor bce = binary_cross_entropy_with_logits(reshape(out.rcnn_cls, {n}), Tensor::from_vector<float>(labels, {n}));
    l.rcnn_loss_cls = sum(bce * Tensor::from_vector<float>(valid, {n})) *
                      (lc.loss_weights.rcnn_cls_weight / std::max(1.0, n_valid));
    // get_box_reg_layer_loss: smooth-L1 (beta 1/9) x code_weights of the canonical GT's codes
    // against (0, 0, 0, dx, dy, dz, 0), reg-valid ROIs only, / #fg; then the corner loss.
    std::vector<int64_t> fg;
    for (int64_t i = 0; i < n; ++i)
        if (t.reg_valid[size_t(i)] > 0) fg.push_back(i);
    l.fg = int64_t(fg.size());
    const Tensor zero = sum(out.rcnn_reg) * 0.0;
    if (fg.empty()) {
        l.rcnn_loss_reg = zero;
        l.rcnn_loss_corner = zero;
    } else {
        const int64_t F = int64_t(fg.size());
        const size_t F7 = size_t(F) * 7;
        std::vector<float> anchors(F7, 0.f), gt(F7), codes(F7), rois(F7), gt_src(F7);
        for (int64_t k = 0; k < F; ++k) {
            const int64_t i = fg[size_t(k)];
            for (int a = 0; a < 7; ++a) {
                gt[size_t(k * 7 + a)] = t.gt_canonical[size_t(i * 7 + a)];
                rois[size_t(k * 7 + a)] = out.rois.boxes[size_t(i * 7 + a)];
                gt_src[size_t(k * 7 + a)] = t.gt_of_rois[size_t(i * 8 + a)];
            }
            for (int a = 3; a < 6; ++a) anchors[size_t(k * 7 + a)] = rois[size_t(k * 7 + a)];
        }
        ResidualCoder().encode(gt.data(), anchors.data(), int(F), codes.data());
        const Tensor idx = Tensor::from_vector<int64_t>(fg, {F});
        const Tensor pred = index_select(out.rcnn_reg, 0, idx);  // (F, 7)
        const std::vector<double>& cw = lc.loss_weights.code_weights;
        LSF_CHECK(cw.size() == 7, "PVRCNNHead: code_weights needs 7 values, got %zu", cw.size());
        const Tensor w = constant(cw, {1, 7}, pred.dtype());
        l.rcnn_loss_reg = sum(smooth_l1(pred, Tensor::from_vector<float>(codes, {F, 7}).to(pred.dtype()), 1.0 / 9.0) * w) *
                          (lc.loss_weights.rcnn_reg_weight / double(F));
        if (lc.corner_loss_regularization) {
            const Tensor boxes = decode_roi_boxes(pred, rois);
            l.rcnn_loss_corner = mean(get_corner_loss_lidar(boxes, Tensor::from_vector<float>(gt_src, {F, 7}).to(pred.dtype()))) *
                                 lc.loss_weights.rcnn_corner_weight;
        } else {
            l.rcnn_loss_corner = zero;
        }
    }
    l.total = l.rcnn_loss_cls + l.rcnn_loss_reg + l.rcnn_loss_corner;
    return l;
}

std::vector<float> PVRCNNHead::predicted_boxes(const Rois& rois, const Tensor& rcnn_reg) const {
    const int64_t n = rois.batch * rois.num_rois;
    LSF_CHECK(rcnn_reg.dim() == 2 && rcnn_reg.size(0) == n && rcnn_reg.size(1) == 7,
              "PVRCNNHead: rcnn_reg %s for %lld ROIs", rcnn_reg.str().c_str(), (long long)n);
    const std::vector<float> codes = rcnn_reg.to(DType::f32).to_vector<float>();
    std::vector<float> local(rois.boxes), out(size_t(n) * 7);
    for (int64_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) local[size_t(i * 7 + a)] = 0.f;  // centre zeroed, heading kept
    ResidualCoder().decode(codes.data(), local.data(), int(n), out.data());
    for (int64_t i = 0; i < n; ++i) {
        const float* r = rois.boxes.data() + i * 7;
        float* o = out.data() + i * 7;
        const float c = std::cos(r[6]), s = std::sin(r[6]), x = o[0], y = o[1];
        o[0] = x * c + y * -s + r[0];  // rotate_points_along_z, then + the ROI centre
        o[1] = x * s + y * c + r[1];
        o[2] = o[2] + r[2];
    }
    return out;
}

std::vector<Detections> PVRCNNHead::post_processing(const PVRCNNHeadOutput& out, const PostProcessingConfig& pp) const {
    const Rois& r = out.rois;
    const std::vector<float> boxes = predicted_boxes(r, out.rcnn_reg);
    const std::vector<float> cls = out.rcnn_cls.to(DType::f32).to_vector<float>();  // (B * R) logits
    std::vector<Detections> d;
    for (int64_t b = 0; b < r.batch; ++b) {
        FramePredictions f;  // score sigmoid(rcnn_cls), label = the ROI label
        f.cls = cls.data() + b * r.num_rois;
        f.boxes = boxes.data() + b * r.num_rois * 7;
        f.labels = r.labels.data() + b * r.num_rois;
        f.num_boxes = r.count.empty() ? r.num_rois : r.count[size_t(b)];
        f.num_class = 1;
        d.push_back(post_process(f, pp));
    }
    return d;
}

}  // namespace lsf::det
