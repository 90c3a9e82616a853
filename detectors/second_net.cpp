// SECONDNet: see second_net.h.
#include "detectors/second_net.h"

#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"

namespace lsf::det {

SECONDNet::SECONDNet(const DetectorConfig& cfg, Rng& rng) : SECONDNet(cfg, rng, "SECONDNet") {}

SECONDNet::SECONDNet(const DetectorConfig& cfg, Rng& rng, const char* type_name) : nn::Module(type_name), cfg_(cfg) {
    validate_config(cfg);
    const ModelConfig& m = cfg.model;
    const int num_point_features = int(cfg.data_config.point_feature_encoding.used_feature_list.size());
    grid_ = grid_info(cfg);
    vfe_ = register_module("vfe", std::make_shared<MeanVFE>(num_point_features));
    backbone_3d_ = register_module(
        "backbone_3d", std::make_shared<VoxelBackBone8x>(m.backbone_3d, num_point_features, grid_, rng));
    map_to_bev_ = register_module("map_to_bev_module", std::make_shared<HeightCompression>(m.map_to_bev));
    backbone_2d_ = register_module("backbone_2d",
                                   std::make_shared<BaseBEVBackbone>(m.backbone_2d, m.map_to_bev.num_bev_features, rng));
    dense_head_ = register_module(
        "dense_head", std::make_shared<AnchorHeadSingle>(m.dense_head, cfg.class_names, backbone_2d_->num_bev_features(),
                                                         grid_, rng));
}

SECONDNetOutput SECONDNet::forward_rpn(const std::vector<const sparse::Voxels*>& frames, StageObserver* obs) {
    SECONDNetOutput o;
    begin_stage(obs, "vfe");
    o.voxels = vfe_->forward(frames);
    end_stage(obs, "vfe", {{"voxel_features", &o.voxels.features}, {"voxel_coords", &o.voxels.coords}});
    begin_stage(obs, "backbone_3d");
    o.backbone_3d = backbone_3d_->forward(o.voxels);
    const Backbone3dOutput& b3 = o.backbone_3d;
    end_stage(obs, "backbone_3d", {{"x_conv1", &b3.x_conv1.features}, {"x_conv2", &b3.x_conv2.features},
                                   {"x_conv3", &b3.x_conv3.features}, {"x_conv4", &b3.x_conv4.features},
                                   {"encoded_spconv_tensor", &b3.out.features}});
    begin_stage(obs, "map_to_bev");
    o.spatial_features = map_to_bev_->forward(o.backbone_3d.out);
    end_stage(obs, "map_to_bev", {{"spatial_features", &o.spatial_features}});
    begin_stage(obs, "backbone_2d");
    o.backbone_2d = backbone_2d_->forward(o.spatial_features);
    end_stage(obs, "backbone_2d", {{"spatial_features_2d", &o.backbone_2d.spatial_features_2d}});
    begin_stage(obs, "dense_head");
    o.rpn = dense_head_->forward(o.backbone_2d.spatial_features_2d);
    end_stage(obs, "dense_head", {{"cls_preds", &o.rpn.cls_preds}, {"box_preds", &o.rpn.box_preds},
                                  {"dir_cls_preds", &o.rpn.dir_cls_preds}});
    return o;
}

void SECONDNet::set_inference_precision(nn::Precision p) {
    nn::require_precision(p, cfg_.model.name + " --precision " + nn::precision_name(p));
    if (p == nn::Precision::int8)
        LSF_CHECK(backbone_2d_->int8().calibration().frames > 0 && !backbone_2d_->int8().calibrating(),
                  "%s --precision int8 needs a calibration first (Detector3D::calibrate_int8)", cfg_.model.name.c_str());
    backbone_2d_->set_inference_precision(p);
    dense_head_->set_inference_precision(p);
}

void SECONDNet::set_train_precision(nn::Precision p) {
    LSF_CHECK(p != nn::Precision::int8, "%s: int8 is an inference precision, not a training one", cfg_.model.name.c_str());
    nn::require_precision(p, cfg_.model.name + " OPTIMIZATION.PRECISION " + nn::precision_name(p) + " (training)");
    backbone_2d_->set_train_precision(p);
}

SECONDNetOutput SECONDNet::forward(const std::vector<const sparse::Voxels*>& frames, StageObserver* obs) {
    return forward_rpn(frames, obs);
}

RpnLoss SECONDNet::loss(const SECONDNetOutput& out, const std::vector<GtBoxes>& gt) const {
    return dense_head_->loss(out.rpn, dense_head_->assign_targets(gt));
}

// Only the anchors that can pass SCORE_THRESH are decoded (predict_boxes_above): the same detections
// as decoding all of them, since post_process drops the rest before NMS.
std::vector<Detections> SECONDNet::post_processing(const SECONDNetOutput& out) const {
    std::vector<Detections> d;
    for (int64_t b = 0; b < out.rpn.cls_preds.size(0); ++b) {
        const PredictedBoxes p = dense_head_->predict_boxes_above(out.rpn, b, cfg_.model.post_processing.score_thresh);
        FramePredictions f;
        f.cls = p.cls_logits.data();
        f.boxes = p.boxes.data();
        f.num_boxes = p.num_anchors;
        f.num_class = int(p.num_class);
        d.push_back(post_process(f, cfg_.model.post_processing));
    }
    return d;
}

}  // namespace lsf::det
