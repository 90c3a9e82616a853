// VoxelSetAbstraction: see voxel_set_abstraction.h.
#include "detectors/backbones_3d/pfe/voxel_set_abstraction.h"

#include <algorithm>
#include <numeric>

#include "detectors/datasets/dataset.h"
#include "lib/ops/ops.h"
#include "lib/point/fps.h"

namespace lsf::det {
namespace {

bool has_source(const PfeConfig& c, const char* s) {
    return std::find(c.features_source.begin(), c.features_source.end(), s) != c.features_source.end();
}

const SaSourceConfig& sa_config(const SaLayerConfig& l, const std::string& src) {
    if (src == "x_conv1") return l.x_conv1;
    if (src == "x_conv2") return l.x_conv2;
    if (src == "x_conv3") return l.x_conv3;
    if (src == "x_conv4") return l.x_conv4;
    LSF_CHECK(src == "raw_points", "VoxelSetAbstraction: unknown feature source '%s'", src.c_str());
    return l.raw_points;
}

const sparse::SparseTensor& conv_output(const Backbone3dOutput& b3, const std::string& src) {
    if (src == "x_conv1") return b3.x_conv1;
    if (src == "x_conv2") return b3.x_conv2;
    if (src == "x_conv3") return b3.x_conv3;
    return b3.x_conv4;
}

struct SourcePoints {          // one x_conv source as a stacked point set
    Tensor xyz;                // (M, 3) f32 voxel centres
    Tensor features;           // (M, C), rows in frame order
    std::vector<int64_t> cnt;  // (B)
};

// common_utils.get_voxel_centers in float32, as upstream: (index + 0.5) * (voxel * stride) + range min.
// Rows are regrouped by frame when the sparse tensor does not store them so (a stable row gather
// that keeps the gradient to the features); the stacked ball query needs frames contiguous.
SourcePoints voxel_centres(const sparse::SparseTensor& st, int stride, const sparse::GridInfo& g, int64_t B) {
    const int64_t M = st.num_active();
    const int32_t* ind = st.indices.data<int32_t>();  // (M, 4) b z y x
    SourcePoints s;
    s.cnt.assign(size_t(B), 0);
    bool sorted = true;
    for (int64_t i = 0; i < M; ++i) {
        LSF_CHECK(ind[i * 4] >= 0 && ind[i * 4] < B, "VoxelSetAbstraction: voxel row %lld has batch index %d of %lld",
                  (long long)i, ind[i * 4], (long long)B);
        ++s.cnt[size_t(ind[i * 4])];
        if (i > 0 && ind[i * 4] < ind[(i - 1) * 4]) sorted = false;
    }
    std::vector<int64_t> order(static_cast<size_t>(M));
    std::iota(order.begin(), order.end(), int64_t(0));
    if (!sorted)
        std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return ind[a * 4] < ind[b * 4]; });
    s.features = sorted ? st.features : group_gather(st.features, Tensor::from_vector<int64_t>(order, {M}));
    s.xyz = Tensor::empty({M, 3}, DType::f32);
    float* p = s.xyz.data<float>();
    float vs[3], lo[3];
    for (int a = 0; a < 3; ++a) {
        vs[a] = float(g.voxel_size[size_t(a)]) * float(stride);
        lo[a] = float(g.point_cloud_range[size_t(a)]);
    }
    for (int64_t r = 0; r < M; ++r) {
        const int32_t* c = ind + order[size_t(r)] * 4;
        for (int a = 0; a < 3; ++a) p[r * 3 + a] = (float(c[3 - a]) + 0.5f) * vs[a] + lo[a];  // x = col 3, z = col 1
    }
    return s;
}

}  // namespace

StackedPoints stack_points(const Batch& batch) {
    StackedPoints s;
    std::vector<float> xyz, feat;
    int64_t c_feat = -1;
    for (const FrameData& f : batch.frames) {
        const int C = f.num_point_features;
        LSF_CHECK(C >= 3 && f.points.size() % size_t(C) == 0, "stack_points: %zu floats for %d features",
                  f.points.size(), C);
        LSF_CHECK(c_feat < 0 || c_feat == C - 3, "stack_points: frames with %lld and %d point features",
                  (long long)c_feat + 3, C);
        c_feat = C - 3;
        const size_t n = f.points.size() / size_t(C);
        for (size_t i = 0; i < n; ++i) {
            xyz.insert(xyz.end(), f.points.begin() + long(i * C), f.points.begin() + long(i * C + 3));
            feat.insert(feat.end(), f.points.begin() + long(i * C + 3), f.points.begin() + long((i + 1) * C));
        }
        s.cnt.push_back(int64_t(n));
    }
    const int64_t N = int64_t(xyz.size() / 3);
    s.xyz = Tensor::from_vector<float>(xyz, {N, 3});
    if (c_feat > 0) s.features = Tensor::from_vector<float>(feat, {N, c_feat});
    return s;
}

VoxelSetAbstraction::VoxelSetAbstraction(const PfeConfig& cfg, const sparse::GridInfo& grid, int64_t num_bev_features,
                                         int64_t num_rawpoint_features, const std::vector<int64_t>& conv_channels,
                                         Rng& rng, DType dtype)
    : nn::Module("VoxelSetAbstraction"), cfg_(cfg), grid_(grid), dtype_(dtype), num_bev_features_(num_bev_features) {
    LSF_CHECK(conv_channels.size() == 4, "VoxelSetAbstraction: %zu x_conv channel counts, need 4", conv_channels.size());
    LSF_CHECK(cfg.sample_method == "FPS", "VoxelSetAbstraction: SAMPLE_METHOD '%s' is not implemented (FPS)",
              cfg.sample_method.c_str());
    int64_t c_in = 0;
    sa_layers_ = register_module("SA_layers", std::make_shared<nn::ModuleList<StackSAModuleMSG>>());
    for (const std::string& src : cfg.features_source) {
        if (src == "bev" || src == "raw_points") continue;
        const SaSourceConfig& sa = sa_config(cfg.sa_layer, src);
        const int level = src.back() - '1';
        LSF_CHECK(src.size() == 7 && level >= 0 && level < 4, "VoxelSetAbstraction: unknown source '%s'", src.c_str());
        // OpenPCDet: INPUT_CHANNELS when given, else MLPS[0][0] (which equals the channels in its configs).
        const int in = sa.input_channels ? *sa.input_channels : sa.mlps.at(0).at(0);
        LSF_CHECK(in == conv_channels[size_t(level)],
                  "MODEL.PFE.SA_LAYER.%s: %d input channels (%s) but %s has %lld (BACKBONE_3D.NUM_FILTERS); set "
                  "INPUT_CHANNELS", src.c_str(), in, sa.input_channels ? "INPUT_CHANNELS" : "MLPS[0][0]", src.c_str(),
                  (long long)conv_channels[size_t(level)]);
        std::vector<std::vector<int>> mlps = sa.mlps;
        for (auto& m : mlps) m.insert(m.begin(), in);
        auto layer = std::make_shared<StackSAModuleMSG>(sa.pool_radius, sa.nsample, mlps, rng, dtype);
        c_in += layer->out_channels();
        sa_layers_->add(layer);
        sa_layer_names_.push_back(src);
        downsample_.push_back(sa.downsample_factor);
    }
    if (has_source(cfg, "bev")) c_in += num_bev_features;
    if (has_source(cfg, "raw_points")) {
        const SaSourceConfig& sa = cfg.sa_layer.raw_points;
        const int in = int(num_rawpoint_features) - 3;
        LSF_CHECK(in >= 0 && (!sa.input_channels || *sa.input_channels == in),
                  "MODEL.PFE.SA_LAYER.raw_points: INPUT_CHANNELS must be C_raw - 3 = %d", in);
        std::vector<std::vector<int>> mlps = sa.mlps;
        for (auto& m : mlps) m.insert(m.begin(), in);
        sa_rawpoints_ = register_module("SA_rawpoints",
                                        std::make_shared<StackSAModuleMSG>(sa.pool_radius, sa.nsample, mlps, rng, dtype));
        c_in += sa_rawpoints_->out_channels();
    }
    c_before_fusion_ = c_in;
    fusion_ = register_module("vsa_point_feature_fusion", std::make_shared<nn::Sequential>());
    fusion_->add(std::make_shared<nn::Linear>(c_in, cfg.num_output_features, false, rng, dtype));
    fusion_->add(std::make_shared<nn::BatchNorm1d>(cfg.num_output_features, 1e-5, 0.1, dtype));
    fusion_->add(std::make_shared<nn::ReLU>());
    bev_stride_ = VoxelBackBone8x::stride()[2];  // HeightCompression's spatial_features_stride (x)
}

Tensor VoxelSetAbstraction::sample_keypoints(const Tensor& xyz, const std::vector<int64_t>& cnt) const {
    for (size_t b = 0; b < cnt.size(); ++b)
        LSF_CHECK(cnt[b] > 0, "VoxelSetAbstraction: frame %zu has no %s to sample keypoints from", b,
                  cfg_.point_source == "raw_points" ? "points" : "voxels");
    return point::farthest_point_sample(xyz, cnt, cfg_.num_keypoints);
}

// interpolate_from_bev_features: keypoint (x, y) -> BEV pixels ((x - x_min) / voxel_x / stride, no
// half-pixel offset), in the module's dtype and upstream's order of operations.
Tensor VoxelSetAbstraction::interpolate_from_bev_features(const Tensor& kp, const std::vector<int64_t>& cnt,
                                                          const Tensor& bev) const {
    LSF_CHECK(bev.dim() == 4 && bev.size(0) == int64_t(cnt.size()) && bev.size(1) == num_bev_features_ &&
                  bev.dtype() == dtype_,
              "VoxelSetAbstraction: expected spatial_features (%zu, %lld, H, W) %s, got %s", cnt.size(),
              (long long)num_bev_features_, dtype_name(dtype_), bev.str().c_str());
    const int64_t N = kp.size(0);
    const float* p = kp.data<float>();
    auto fill = [&](auto* xy) {
        using T = std::remove_pointer_t<decltype(xy)>;
        for (int64_t i = 0; i < N; ++i) {
            xy[i * 2] = ((T(p[i * 3]) - T(grid_.point_cloud_range[0])) / T(grid_.voxel_size[0])) / T(bev_stride_);
            xy[i * 2 + 1] = ((T(p[i * 3 + 1]) - T(grid_.point_cloud_range[1])) / T(grid_.voxel_size[1])) / T(bev_stride_);
        }
    };
    Tensor xy = Tensor::empty({N, 2}, dtype_);
    if (dtype_ == DType::f64) fill(xy.data<double>());
    else fill(xy.data<float>());
    return bilinear_interpolate(bev, xy, cnt);
}

PointFeatures VoxelSetAbstraction::forward(const StackedPoints& points, const Backbone3dOutput& b3,
                                           const Tensor& spatial_features) {
    const int64_t B = int64_t(points.cnt.size()), K = cfg_.num_keypoints;
    LSF_CHECK(points.xyz.dim() == 2 && points.xyz.size(1) == 3 && points.xyz.dtype() == DType::f32 &&
                  std::accumulate(points.cnt.begin(), points.cnt.end(), int64_t(0)) == points.xyz.size(0),
              "VoxelSetAbstraction: points xyz %s do not match the frame counts", points.xyz.str().c_str());
    PointFeatures o;
    // get_sampled_points
    SourcePoints centres;
    if (cfg_.point_source == "voxel_centers") centres = voxel_centres(b3.x_conv1, 1, grid_, B);  // SubM: the input voxels
    const Tensor& src = cfg_.point_source == "raw_points" ? points.xyz : centres.xyz;
    const Tensor idx = sample_keypoints(src, cfg_.point_source == "raw_points" ? points.cnt : centres.cnt);
    o.keypoint_cnt.assign(size_t(B), K);
    o.keypoints = Tensor::empty({B * K, 3}, DType::f32);
    o.point_coords = Tensor::empty({B * K, 4}, DType::f32);
    const int64_t* ix = idx.data<int64_t>();
    const float* s = src.data<float>();
    float* kp = o.keypoints.data<float>();
    float* pc = o.point_coords.data<float>();
    for (int64_t i = 0; i < B * K; ++i) {
        pc[i * 4] = float(i / K);
        for (int a = 0; a < 3; ++a) pc[i * 4 + 1 + a] = kp[i * 3 + a] = s[ix[i] * 3 + a];
    }

    std::vector<Tensor> parts;  // upstream's order: bev, raw_points, the x_conv sources as listed
    if (has_source(cfg_, "bev")) parts.push_back(interpolate_from_bev_features(o.keypoints, o.keypoint_cnt, spatial_features));
    if (sa_rawpoints_) {
        const Tensor f = points.features.defined() ? points.features.to(dtype_) : Tensor();
        parts.push_back(sa_rawpoints_->forward(points.xyz, points.cnt, o.keypoints, o.keypoint_cnt, f));
    }
    for (size_t k = 0; k < sa_layer_names_.size(); ++k) {
        const sparse::SparseTensor& st = conv_output(b3, sa_layer_names_[k]);
        LSF_CHECK(st.features.defined() && st.features.dtype() == dtype_, "VoxelSetAbstraction: %s features %s, module %s",
                  sa_layer_names_[k].c_str(), st.features.defined() ? st.features.str().c_str() : "undefined",
                  dtype_name(dtype_));
        const SourcePoints sp = voxel_centres(st, downsample_[k], grid_, B);
        parts.push_back((*sa_layers_)[k].forward(sp.xyz, sp.cnt, o.keypoints, o.keypoint_cnt, sp.features));
    }
    o.point_features_before_fusion = parts.size() == 1 ? parts[0] : concat(parts, 1);
    o.point_features = fusion_->forward(o.point_features_before_fusion);
    return o;
}

}  // namespace lsf::det
