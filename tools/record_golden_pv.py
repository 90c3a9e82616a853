#!/usr/bin/python3
# Records the golden reference of PV-RCNN's first half (docs/detectors.md): OpenPCDet's
# VoxelSetAbstraction (pcdet/models/backbones_3d/pfe/voxel_set_abstraction.py: FPS keypoints on the raw
# points, bilinear BEV features, StackSAModuleMSG on the raw points and on the voxel centres of two
# sparse levels, vsa_point_feature_fusion) and PointHeadSimple (dense_heads/point_head_simple.py +
# point_head_template.py: make_fc_layers, assign_stack_targets with GT_EXTRA_WIDTH through
# roiaware_pool3d's points_in_boxes_gpu, SigmoidFocalClassificationLoss), rewritten for the CPU in plain
# torch, run in float64 on float32-rounded seeded weights, in eval and training mode. The pointnet2_stack
# kernels come from record_golden_point.py. Writes data/golden/pv_rcnn_point.lsfckp for
# tests/golden/test_golden_pv.cpp. Usage: tools/record_golden_pv.py [OUT]
import math
import os
import sys

import numpy as np
import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from record_golden import write_container  # noqa: E402
from record_golden_point import StackSAModuleMSG, bilinear_interpolate_torch, vsa_keypoints  # noqa: E402

SEED = 20261222
RANGE, VOXEL, BEV_STRIDE = [0.0, -4.0, -1.0, 6.4, 4.0, 1.0], [0.1, 0.1, 0.2], 8
FRAME_POINTS, C_RAW, C_BEV, H, W = [150, 110], 4, 6, 10, 8
PFE = dict(NUM_KEYPOINTS=24, NUM_OUTPUT_FEATURES=8, FEATURES_SOURCE=['bev', 'x_conv2', 'raw_points', 'x_conv1'],
           SA_LAYER=dict(raw_points=dict(MLPS=[[4, 4], [5]], POOL_RADIUS=[0.4, 0.8], NSAMPLE=[4, 8]),
                         x_conv1=dict(DOWNSAMPLE_FACTOR=1, MLPS=[[3, 4], [4]], POOL_RADIUS=[0.3, 0.6], NSAMPLE=[4, 4]),
                         x_conv2=dict(DOWNSAMPLE_FACTOR=2, INPUT_CHANNELS=5, MLPS=[[6], [4, 6]], POOL_RADIUS=[0.6, 1.2], NSAMPLE=[4, 8])))
CONV_CHANNELS = dict(x_conv1=3, x_conv2=5)
CLS_FC, GT_EXTRA_WIDTH, POINT_CLS_WEIGHT = [8, 6], [0.2, 0.2, 0.2], 1.0
GT = [[[2.0, 1.0, 0.0, 2.0, 1.2, 1.0, 0.3], [4.5, -2.0, 0.2, 1.5, 1.0, 1.2, -1.0]],
      [[3.0, 0.0, 0.0, 2.5, 1.5, 1.4, 1.2]]]


# ---------------- the modules, as OpenPCDet writes them ----------------
def get_voxel_centers(voxel_coords, downsample_times, voxel_size, point_cloud_range):
    """common_utils.get_voxel_centers (float32)."""
    voxel_centers = voxel_coords[:, [2, 1, 0]].float()
    voxel_size = torch.tensor(voxel_size).float() * downsample_times
    pc_range = torch.tensor(point_cloud_range[0:3]).float()
    return (voxel_centers + 0.5) * voxel_size + pc_range


class VoxelSetAbstraction(nn.Module):
    def __init__(self, cfg, num_bev_features, num_rawpoint_features):
        super().__init__()
        self.cfg = cfg
        self.SA_layers, self.SA_layer_names, self.downsample_times_map = nn.ModuleList(), [], {}
        c_in = 0
        for src in cfg['FEATURES_SOURCE']:
            if src in ['bev', 'raw_points']:
                continue
            sa = cfg['SA_LAYER'][src]
            self.downsample_times_map[src] = sa['DOWNSAMPLE_FACTOR']
            cin = sa.get('INPUT_CHANNELS', sa['MLPS'][0][0])  # upstream: INPUT_CHANNELS, else MLPS[0][0]
            assert cin == CONV_CHANNELS[src]
            mlps = [[cin + 3] + m for m in sa['MLPS']]  # build_local_aggregation_module + use_xyz
            self.SA_layers.append(StackSAModuleMSG(sa['POOL_RADIUS'], sa['NSAMPLE'], mlps))
            self.SA_layer_names.append(src)
            c_in += sum(m[-1] for m in mlps)
        if 'bev' in cfg['FEATURES_SOURCE']:
            c_in += num_bev_features
        if 'raw_points' in cfg['FEATURES_SOURCE']:
            sa = cfg['SA_LAYER']['raw_points']
            mlps = [[num_rawpoint_features - 3 + 3] + m for m in sa['MLPS']]
            self.SA_rawpoints = StackSAModuleMSG(sa['POOL_RADIUS'], sa['NSAMPLE'], mlps)
            c_in += sum(m[-1] for m in mlps)
        self.vsa_point_feature_fusion = nn.Sequential(
            nn.Linear(c_in, cfg['NUM_OUTPUT_FEATURES'], bias=False), nn.BatchNorm1d(cfg['NUM_OUTPUT_FEATURES']),
            nn.ReLU())
        self.num_point_features_before_fusion = c_in

    def interpolate_from_bev_features(self, keypoints, bev_features, batch_size, bev_stride):
        x_idxs = (keypoints[:, 1] - RANGE[0]) / VOXEL[0]
        y_idxs = (keypoints[:, 2] - RANGE[1]) / VOXEL[1]
        x_idxs, y_idxs = x_idxs / bev_stride, y_idxs / bev_stride
        out = []
        for k in range(batch_size):
            m = keypoints[:, 0] == k
            out.append(bilinear_interpolate_torch(bev_features[k].permute(1, 2, 0), x_idxs[m], y_idxs[m]))
        return torch.cat(out, dim=0)

    def get_sampled_points(self, points, batch_size):
        K, kps = self.cfg['NUM_KEYPOINTS'], []
        for b in range(batch_size):
            p = points[points[:, 0] == b][:, 1:4]
            idx = vsa_keypoints(p.numpy(), K)
            kps.append(p[torch.as_tensor(idx)])
        kp = torch.cat(kps, 0)
        bidx = torch.arange(batch_size).view(-1, 1).repeat(1, K).view(-1, 1)
        return torch.cat((bidx.float(), kp), dim=1)

    def forward(self, d):
        B = d['batch_size']
        keypoints = self.get_sampled_points(d['points'], B)
        parts = []
        if 'bev' in self.cfg['FEATURES_SOURCE']:
            parts.append(self.interpolate_from_bev_features(keypoints, d['spatial_features'], B, BEV_STRIDE))
        new_xyz = keypoints[:, 1:4].contiguous()
        new_cnt = [int((keypoints[:, 0] == k).sum()) for k in range(B)]
        if 'raw_points' in self.cfg['FEATURES_SOURCE']:
            raw = d['points']
            cnt = [int((raw[:, 0] == k).sum()) for k in range(B)]
            f, _ = self.SA_rawpoints(raw[:, 1:4], cnt, new_xyz, new_cnt, raw[:, 4:].double())
            parts.append(f)
        for k, src in enumerate(self.SA_layer_names):
            coords, feats = d['multi_scale_3d_features'][src]
            xyz = get_voxel_centers(coords[:, 1:4], self.downsample_times_map[src], VOXEL, RANGE)
            cnt = [int((coords[:, 0] == b).sum()) for b in range(B)]
            f, _ = self.SA_layers[k](xyz, cnt, new_xyz, new_cnt, feats)
            parts.append(f)
        pf = torch.cat(parts, dim=-1)
        d['point_features_before_fusion'] = pf
        d['point_features'] = self.vsa_point_feature_fusion(pf)
        d['point_coords'] = keypoints
        return d


def points_in_boxes_gpu(pts, boxes):
    """roiaware_pool3d points_in_boxes_kernel + check_pt_in_box3d (float32, MARGIN 1e-5): first box or -1."""
    out = np.full(pts.shape[0], -1, np.int64)
    pts, boxes = pts.astype(np.float32), boxes.astype(np.float32)
    for i, (x, y, z) in enumerate(pts):
        for k, (cx, cy, cz, dx, dy, dz, rz) in enumerate(boxes):
            if abs(z - cz) > dz / np.float32(2.0):
                continue
            c, s = np.float32(math.cos(-rz)), np.float32(math.sin(-rz))
            lx = (x - cx) * c + (y - cy) * (-s)
            ly = (x - cx) * s + (y - cy) * c
            if abs(lx) < dx / 2.0 + 1e-5 and abs(ly) < dy / 2.0 + 1e-5:
                out[i] = k
                break
    return out


class PointHeadSimple(nn.Module):
    def __init__(self, num_class, input_channels):
        super().__init__()
        self.num_class, layers, c = num_class, [], input_channels
        for w in CLS_FC:  # make_fc_layers
            layers += [nn.Linear(c, w, bias=False), nn.BatchNorm1d(w), nn.ReLU()]
            c = w
        layers.append(nn.Linear(c, num_class, bias=True))
        self.cls_layers = nn.Sequential(*layers)

    def assign_targets(self, point_coords, gt_boxes):
        labels = torch.zeros(point_coords.shape[0], dtype=torch.long)
        for k, boxes in enumerate(gt_boxes):
            m = point_coords[:, 0] == k
            pts = point_coords[m][:, 1:4].numpy()
            b = np.array(boxes, np.float32)
            big = b.copy()
            big[:, 3:6] += np.array(GT_EXTRA_WIDTH, np.float32)  # enlarge_box3d
            fg = points_in_boxes_gpu(pts, b) >= 0
            ignore = fg ^ (points_in_boxes_gpu(pts, big) >= 0)
            single = torch.zeros(int(m.sum()), dtype=torch.long)
            single[torch.as_tensor(ignore)] = -1
            single[torch.as_tensor(fg)] = 1
            labels[m] = single
        return labels

    @staticmethod
    def focal(pred, target, weights, alpha=0.25, gamma=2.0):
        """loss_utils.SigmoidFocalClassificationLoss."""
        p = torch.sigmoid(pred)
        alpha_weight = target * alpha + (1 - target) * (1 - alpha)
        pt = target * (1.0 - p) + (1.0 - target) * p
        bce = torch.clamp(pred, min=0) - pred * target + torch.log1p(torch.exp(-torch.abs(pred)))
        return alpha_weight * torch.pow(pt, gamma) * bce * weights.unsqueeze(-1)

    def get_cls_layer_loss(self, labels, preds):
        positives = labels > 0
        cls_weights = ((labels == 0) * 1.0 + 1.0 * positives).double()
        cls_weights /= torch.clamp(positives.sum(dim=0).double(), min=1.0)
        one_hot = preds.new_zeros(*list(labels.shape), self.num_class + 1)
        one_hot.scatter_(-1, (labels * (labels >= 0).long()).unsqueeze(dim=-1).long(), 1.0)
        return self.focal(preds, one_hot[..., 1:], cls_weights).sum() * POINT_CLS_WEIGHT

    def forward(self, d):
        preds = self.cls_layers(d['point_features_before_fusion'])  # USE_POINT_FEATURES_BEFORE_FUSION
        d['point_cls_preds'] = preds
        d['point_cls_scores'], _ = torch.sigmoid(preds).max(dim=-1)
        return d


class Net(nn.Module):
    def __init__(self):
        super().__init__()
        self.pfe = VoxelSetAbstraction(PFE, C_BEV, C_RAW)
        self.point_head = PointHeadSimple(1, self.pfe.num_point_features_before_fusion)


def seeded(net, g):
    """Deterministic weights rounded to float32: He-scaled convs / linears, BN away from the identity."""
    sd = {}
    for name, t in net.state_dict().items():
        if name.endswith('num_batches_tracked'):
            v = torch.zeros((), dtype=torch.int64)
        elif name.endswith('running_mean'):
            v = 0.1 * torch.randn(t.shape, generator=g, dtype=torch.float64)
        elif name.endswith('running_var'):
            v = 0.7 + 0.6 * torch.rand(t.shape, generator=g, dtype=torch.float64)
        elif t.dim() == 1:  # BN weight / bias, the last linear's bias
            v = (0.8 + 0.4 * torch.rand(t.shape, generator=g, dtype=torch.float64)) if name.endswith('weight') \
                else 0.1 * torch.randn(t.shape, generator=g, dtype=torch.float64)
        else:  # Conv2d 1x1 (C_out, C_in, 1, 1) or Linear (C_out, C_in): fan-in C_in
            v = math.sqrt(2.0 / t.shape[1]) * torch.randn(t.shape, generator=g, dtype=torch.float64)
        sd[name] = v if v.dtype == torch.int64 else v.float().double()
    return sd


# ---------------- the case ----------------
def make_points(g):
    """Per frame: half the points inside the GT boxes (some in the ignore band), the rest in the scene."""
    frames = []
    for b, n in enumerate(FRAME_POINTS):
        boxes = torch.tensor(GT[b], dtype=torch.float64)
        n_in = n // 2
        k = torch.randint(0, boxes.shape[0], (n_in,), generator=g)
        local = (torch.rand(n_in, 3, generator=g, dtype=torch.float64) - 0.5) * 1.1 * boxes[k, 3:6]
        c, s = torch.cos(boxes[k, 6]), torch.sin(boxes[k, 6])
        inside = torch.stack([local[:, 0] * c - local[:, 1] * s, local[:, 0] * s + local[:, 1] * c, local[:, 2]], 1)
        inside = inside + boxes[k, 0:3]
        lo, hi = torch.tensor([0.2, -3.6, -0.9]), torch.tensor([6.2, 3.6, 0.9])
        scene = lo + (hi - lo) * torch.rand(n - n_in, 3, generator=g, dtype=torch.float64)
        p = torch.cat([inside, scene], 0)[torch.randperm(n, generator=g)]
        inten = torch.rand(n, 1, generator=g, dtype=torch.float64)
        frames.append(torch.cat([torch.full((n, 1), float(b), dtype=torch.float64), p, inten], 1).float())
    return torch.cat(frames, 0)


def voxels(points, stride, channels, g):
    """The unique voxels at `stride` of the points, frame by frame, with random float32-rounded features."""
    xyz = points[:, 1:4].double()
    idx = torch.floor((xyz - torch.tensor(RANGE[0:3], dtype=torch.float64)) / torch.tensor(VOXEL, dtype=torch.float64))
    idx = torch.div(idx.long(), stride, rounding_mode='floor')
    rows, seen = [], set()
    for i in range(points.shape[0]):
        key = (int(points[i, 0]), int(idx[i, 2]), int(idx[i, 1]), int(idx[i, 0]))  # b z y x
        if key not in seen:
            seen.add(key)
            rows.append(key)
    coords = torch.tensor(rows, dtype=torch.int32)
    feats = torch.randn(coords.shape[0], channels, generator=g, dtype=torch.float64).float().double()
    return coords, feats


def main():
    out_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), '..', 'data', 'golden',
                                                                   'pv_rcnn_point.lsfckp')
    g = torch.Generator().manual_seed(SEED)
    points = make_points(g)
    c1, f1 = voxels(points, 1, CONV_CHANNELS['x_conv1'], g)
    c2, f2 = voxels(points, 2, CONV_CHANNELS['x_conv2'], g)
    bev = torch.randn(len(FRAME_POINTS), C_BEV, H, W, generator=g, dtype=torch.float64).float().double()
    net = Net().double()
    init = seeded(net, g)
    t = [('points', points.numpy()), ('x_conv1/indices', c1.numpy()), ('x_conv1/features', f1.numpy()),
         ('x_conv2/indices', c2.numpy()), ('x_conv2/features', f2.numpy()), ('spatial_features', bev.numpy())]
    for b, boxes in enumerate(GT):
        t.append(('gt/%d' % b, np.array(boxes, np.float32)))
    for name, v in init.items():
        t.append(('init/' + name, v.numpy()))
    probe = None
    for mode in ['eval', 'train']:
        net.load_state_dict(init)
        net.train(mode == 'train')
        leaves = [f1.clone().requires_grad_(True), f2.clone().requires_grad_(True), bev.clone().requires_grad_(True)]
        d = dict(batch_size=len(FRAME_POINTS), points=points, spatial_features=leaves[2],
                 multi_scale_3d_features=dict(x_conv1=(c1, leaves[0]), x_conv2=(c2, leaves[1])))
        d = net.point_head(net.pfe(d))
        p = mode + '/'
        t += [(p + 'point_coords', d['point_coords'].numpy()),
              (p + 'point_features_before_fusion', d['point_features_before_fusion'].detach().numpy()),
              (p + 'point_features', d['point_features'].detach().numpy()),
              (p + 'point_cls_preds', d['point_cls_preds'].detach().numpy()),
              (p + 'point_cls_scores', d['point_cls_scores'].detach().numpy())]
        if mode == 'eval':
            continue
        labels = net.point_head.assign_targets(d['point_coords'], GT)
        assert int((labels > 0).sum()) >= 2 and int((labels < 0).sum()) >= 1, labels
        loss = net.point_head.get_cls_layer_loss(labels, d['point_cls_preds'])
        probe = torch.randn(d['point_features'].shape, generator=g, dtype=torch.float64)
        probe_s = torch.randn(d['point_cls_scores'].shape, generator=g, dtype=torch.float64)
        total = loss + (d['point_features'] * probe).sum() + (d['point_cls_scores'] * probe_s).sum()
        total.backward()
        t += [('train/point_cls_labels', labels.numpy()), ('train/point_loss_cls', loss.detach().numpy()),
              ('train/probe/point_features', probe.numpy()), ('train/probe/point_cls_scores', probe_s.numpy()),
              ('train/total', total.detach().numpy()), ('train/grad/x_conv1', leaves[0].grad.numpy()),
              ('train/grad/x_conv2', leaves[1].grad.numpy()), ('train/grad/spatial_features', leaves[2].grad.numpy())]
        for name, prm in net.named_parameters():
            t.append(('train/grad/' + name, prm.grad.numpy()))
        for name, v in net.state_dict().items():
            if 'running' in name or 'num_batches' in name:
                t.append(('train/after/' + name, v.clone().numpy()))
    text = [('about', 'tools/record_golden_pv.py seed %d, torch %s' % (SEED, torch.__version__))]
    write_container(out_path, t, text)
    print('wrote %s (%d bytes, %d tensors)' % (out_path, os.path.getsize(out_path), len(t)))


if __name__ == '__main__':
    main()
