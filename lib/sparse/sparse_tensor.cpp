// SparseTensor ops (see sparse_tensor.h): map lookup/build per indice_key, then the conv kernels of
// conv_kernels.h (f32 fast path, f64 reference loops), recorded for autograd when needed.
#include "lib/sparse/sparse_tensor.h"

#include "lib/autograd/autograd.h"
#include "lib/ops/ops.h"
#include "lib/sparse/conv_kernels.h"
#include "lib/sparse/feature_kernels.h"

namespace lsf::sparse {
namespace {

void check_features(const Tensor& f, const char* what) {
    LSF_CHECK(f.dim() == 2, "%s: features must be (M, C), got %s", what, f.str().c_str());
    LSF_CHECK(f.dtype() == DType::f32 || f.dtype() == DType::f64, "%s: features must be f32 or f64, got %s", what,
              dtype_name(f.dtype()));
}

void check_weight(const SparseTensor& x, const Tensor& w, const Tensor& b, int K, const char* what) {
    LSF_CHECK(w.dim() == 3 && w.size(0) == K && w.size(1) == x.channels(),
              "%s: weight must be (K=%d, C_in=%lld, C_out), got %s", what, K, (long long)x.channels(), w.str().c_str());
    LSF_CHECK(w.dtype() == x.features.dtype(), "%s: weight dtype %s != features dtype %s", what,
              dtype_name(w.dtype()), dtype_name(x.features.dtype()));
    if (b.defined())
        LSF_CHECK(b.dim() == 1 && b.size(0) == w.size(2) && b.dtype() == w.dtype(), "%s: bias must be (%lld) %s, got %s",
                  what, (long long)w.size(2), dtype_name(w.dtype()), b.str().c_str());
}

template <class T> void forward_t(const Tensor& x, const Tensor& w, const PairView& v, Tensor& y) {
    const int cin = int(w.size(1)), cout = int(w.size(2));
    if constexpr (std::is_same_v<T, float>) sconv_forward(x.data<float>(), cin, w.data<float>(), cout, v, y.data<float>());
    else sconv_forward_ref(x.data<T>(), cin, w.data<T>(), cout, v, y.data<T>());
}
template <class T> void backward_t(const Tensor& x, const Tensor& w, const Tensor& gy, const PairView& v, Tensor* dx,
                                   Tensor* dw) {
    const int cin = int(w.size(1)), cout = int(w.size(2));
    if (dx) {
        if constexpr (std::is_same_v<T, float>)
            sconv_backward_input(gy.data<float>(), cout, w.data<float>(), cin, v, dx->data<float>());
        else sconv_backward_input_ref(gy.data<T>(), cout, w.data<T>(), cin, v, dx->data<T>());
    }
    if (dw) {
        if constexpr (std::is_same_v<T, float>)
            sconv_backward_weight(x.data<float>(), cin, gy.data<float>(), cout, v, dw->data<float>());
        else sconv_backward_weight_ref(x.data<T>(), cin, gy.data<T>(), cout, v, dw->data<T>());
    }
}

// y = conv(x) over the map (transposed for the inverse conv) + bias; records dX, dW, db.
Tensor conv_features(const Tensor& x, const Tensor& w, const Tensor& b, std::shared_ptr<const KernelMap> map,
                     bool transposed, Op op) {
    const char* name = op_name(op);
    const PairView v = pair_view(*map, transposed);
    LSF_CHECK(x.size(0) == v.n_in, "%s: %lld feature rows but the kernel map expects %lld", name,
              (long long)x.size(0), (long long)v.n_in);
    const Tensor xc = x.detach(), wc = w.detach();
    Tensor y = Tensor::empty({v.n_out, w.size(2)}, x.dtype());
    if (x.dtype() == DType::f32) forward_t<float>(xc, wc, v, y);
    else forward_t<double>(xc, wc, v, y);
    if (b.defined()) add_(y, b.detach());
    if (needs_grad(x, w, b)) {
        const bool need_x = x.requires_grad(), need_w = w.requires_grad(), need_b = b.defined() && b.requires_grad();
        const bool has_b = b.defined();
        record(y, op, {x, w, b}, [xc, wc, map, transposed, need_x, need_w, need_b, has_b](const Tensor& gy) {
            const PairView v = pair_view(*map, transposed);
            const Tensor g = gy.detach();
            Tensor dx, dw, db;
            if (need_x) dx = Tensor::empty(xc.shape(), xc.dtype());
            if (need_w) dw = Tensor::empty(wc.shape(), wc.dtype());
            if (xc.dtype() == DType::f32) backward_t<float>(xc, wc, g, v, need_x ? &dx : nullptr, need_w ? &dw : nullptr);
            else backward_t<double>(xc, wc, g, v, need_x ? &dx : nullptr, need_w ? &dw : nullptr);
            if (need_b) db = sum(g, {0});
            return Grads{dx, dw, has_b ? db : Tensor()};
        });
    }
    return y;
}

SparseTensor with_features(const SparseTensor& x, Tensor f, Tensor indices, const GridShape& s) {
    SparseTensor o;
    o.features = std::move(f);
    o.indices = std::move(indices);
    o.spatial_shape = {s.d, s.h, s.w};
    o.batch_size = s.batch;
    o.cache = x.cache;
    return o;
}

Tensor coords_tensor(const std::vector<int32_t>& c) {
    Tensor t = Tensor::empty({int64_t(c.size() / 4), 4}, DType::i32);
    std::copy(c.begin(), c.end(), t.data<int32_t>());
    return t;
}

}  // namespace

SparseTensor SparseTensor::replace_feature(const Tensor& f) const {
    check_features(f, "replace_feature");
    LSF_CHECK(f.size(0) == num_active(), "replace_feature: %lld rows for %lld active sites", (long long)f.size(0),
              (long long)num_active());
    SparseTensor o = *this;
    o.features = f;
    return o;
}

SparseTensor sparse_tensor(const Tensor& features, const Tensor& indices, const Int3& spatial_shape, int batch_size) {
    check_features(features, "sparse_tensor");
    check_shape(indices, {features.size(0), 4}, "sparse_tensor indices");
    check_dtype(indices, DType::i32, "sparse_tensor indices");
    LSF_CHECK(batch_size >= 1 && spatial_shape[0] >= 1 && spatial_shape[1] >= 1 && spatial_shape[2] >= 1,
              "sparse_tensor: bad batch %d / spatial shape (%d, %d, %d)", batch_size, spatial_shape[0],
              spatial_shape[1], spatial_shape[2]);
    SparseTensor t;
    t.features = features;
    t.indices = indices;
    t.spatial_shape = spatial_shape;
    t.batch_size = batch_size;
    check_coords(indices.data<int32_t>(), indices.size(0), t.grid());
    t.cache = std::make_shared<IndiceCache>();
    return t;
}

SparseTensor subm_conv3d(const SparseTensor& x, const Tensor& weight, const Tensor& bias, const Int3& ksize,
                         const std::string& key) {
    check_weight(x, weight, bias, ksize[0] * ksize[1] * ksize[2], "subm_conv3d");
    LSF_CHECK(x.cache != nullptr, "subm_conv3d: tensor has no map cache (create it with sparse_tensor())");
    auto it = x.cache->entries.find(key);
    if (it == x.cache->entries.end()) {
        IndiceEntry e;
        e.map = std::make_shared<KernelMap>(
            kernel_map_subm(x.indices.data<int32_t>(), x.num_active(), x.grid(), ksize));
        e.in_indices = e.out_indices = x.indices;
        e.in_shape = e.out_shape = x.grid();
        e.subm = true;
        e.geom = {ksize, {1, 1, 1}, {ksize[0] / 2, ksize[1] / 2, ksize[2] / 2}};
        it = x.cache->entries.emplace(key, std::move(e)).first;
    }
    const IndiceEntry& e = it->second;
    LSF_CHECK(e.subm && e.geom.ksize == ksize && e.map->n_in == x.num_active() &&
                  e.in_indices.impl_ptr() == x.indices.impl_ptr(),
              "subm_conv3d: indice_key '%s' belongs to another level or kernel size", key.c_str());
    Tensor y = conv_features(x.features, weight, bias, e.map, false, Op::subm_conv3d);
    return with_features(x, y, x.indices, x.grid());
}

SparseTensor sparse_conv3d(const SparseTensor& x, const Tensor& weight, const Tensor& bias, const ConvGeometry& g,
                           const std::string& key) {
    check_weight(x, weight, bias, g.volume(), "sparse_conv3d");
    LSF_CHECK(x.cache != nullptr, "sparse_conv3d: tensor has no map cache (create it with sparse_tensor())");
    auto it = x.cache->entries.find(key);
    if (it == x.cache->entries.end()) {
        IndiceEntry e;
        std::vector<int32_t> oc;
        e.map = std::make_shared<KernelMap>(kernel_map_conv(x.indices.data<int32_t>(), x.num_active(), x.grid(), g, &oc));
        e.in_indices = x.indices;
        e.in_shape = x.grid();
        e.out_shape = conv_output_shape(x.grid(), g);
        e.geom = g;
        e.out_indices = coords_tensor(oc);
        it = x.cache->entries.emplace(key, std::move(e)).first;
    }
    const IndiceEntry& e = it->second;
    LSF_CHECK(!e.subm && e.geom.ksize == g.ksize && e.geom.stride == g.stride && e.geom.pad == g.pad &&
                  e.in_indices.impl_ptr() == x.indices.impl_ptr(),
              "sparse_conv3d: indice_key '%s' was built for another input or geometry", key.c_str());
    Tensor y = conv_features(x.features, weight, bias, e.map, false, Op::sparse_conv3d);
    return with_features(x, y, e.out_indices, e.out_shape);
}

SparseTensor sparse_inverse_conv3d(const SparseTensor& x, const Tensor& weight, const Tensor& bias,
                                   const std::string& key) {
    LSF_CHECK(x.cache != nullptr, "sparse_inverse_conv3d: tensor has no map cache");
    auto it = x.cache->entries.find(key);
    LSF_CHECK(it != x.cache->entries.end() && !it->second.subm && it->second.map,
              "sparse_inverse_conv3d: no strided conv with indice_key '%s' ran on this tensor's input", key.c_str());
    const IndiceEntry& e = it->second;
    check_weight(x, weight, bias, e.geom.volume(), "sparse_inverse_conv3d");
    LSF_CHECK(x.num_active() == e.map->n_out, "sparse_inverse_conv3d: %lld rows, but '%s' produced %lld",
              (long long)x.num_active(), key.c_str(), (long long)e.map->n_out);
    Tensor y = conv_features(x.features, weight, bias, e.map, true, Op::sparse_inverse_conv3d);
    return with_features(x, y, e.in_indices, e.in_shape);
}

SparseTensor sparse_batch_norm_relu(const SparseTensor& x, const Tensor& gamma, const Tensor& beta,
                                    Tensor& running_mean, Tensor& running_var, bool training, double momentum,
                                    double eps) {
    return x.replace_feature(batch_norm_relu(x.features, gamma, beta, running_mean, running_var, training, momentum, eps));
}

Tensor sparse_to_dense(const SparseTensor& x) {
    const GridShape s = x.grid();
    const int64_t c = x.channels(), n = x.num_active();
    const Tensor f = x.features.detach(), idx = x.indices;
    Tensor d = Tensor::empty({s.batch, c, s.d, s.h, s.w}, f.dtype());
    if (f.dtype() == DType::f32)
        scatter_to_dense(f.data<float>(), idx.data<int32_t>(), n, int(c), s.batch, s.d, s.h, s.w, d.data<float>());
    else scatter_to_dense(f.data<double>(), idx.data<int32_t>(), n, int(c), s.batch, s.d, s.h, s.w, d.data<double>());
    if (needs_grad(x.features))
        record(d, Op::sparse_to_dense, {x.features}, [idx, s, n, c](const Tensor& g) {
            Tensor gf = Tensor::empty({n, c}, g.dtype());
            if (g.dtype() == DType::f32)
                gather_from_dense(g.data<float>(), idx.data<int32_t>(), n, int(c), s.batch, s.d, s.h, s.w,
                                  gf.data<float>());
            else gather_from_dense(g.data<double>(), idx.data<int32_t>(), n, int(c), s.batch, s.d, s.h, s.w,
                                   gf.data<double>());
            return Grads{gf};
        });
    return d;
}

Tensor height_compression(const SparseTensor& x) {
    const Tensor d = sparse_to_dense(x);
    return reshape(d, {x.batch_size, x.channels() * x.spatial_shape[0], x.spatial_shape[1], x.spatial_shape[2]});
}

}  // namespace lsf::sparse
