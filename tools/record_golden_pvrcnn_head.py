#!/usr/bin/python3
# Records the golden reference of PV-RCNN's second stage (docs/detectors.md, PVRCNNHead): OpenPCDet's
# pcdet/models/roi_heads/pvrcnn_head.py (get_global_grid_points_of_roi, roi_grid_pool, the shared FC,
# cls and reg layers) with roi_head_template.py's losses (BCE on sigmoid, WeightedSmoothL1 of the
# ResidualCoder codes, get_corner_loss_lidar) and generate_predicted_boxes, rewritten for the CPU in
# plain torch on top of tools/record_golden_point.py's pointnet2_stack rewrite (ball query as float32
# loops, QueryAndGroup, StackSAModuleMSG). Runs in float64 on float32-rounded seeded weights and inputs;
# writes data/golden/pvrcnn_head.lsfckp for tests/golden/test_golden_pvrcnn_head.cpp.
# Usage: tools/record_golden_pvrcnn_head.py [OUT]
import math
import os
import sys

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from record_golden import write_container  # noqa: E402
from record_golden_point import StackSAModuleMSG  # noqa: E402

SEED = 20261222
CFG = dict(C=5, GRID_SIZE=6, MLPS=[[4, 4], [6]], POOL_RADIUS=[0.8, 1.6], NSAMPLE=[4, 8], SHARED_FC=[16, 8],
           CLS_FC=[8, 8], REG_FC=[8, 8], DP_RATIO=0.0, B=2, R=3, KEYPOINTS=[40, 30])


# ---------------- common_utils / box_utils / loss_utils (verbatim semantics) ----------------
def rotate_points_along_z(points, angle):
    cosa, sina = torch.cos(angle), torch.sin(angle)
    zeros, ones = angle.new_zeros(points.shape[0]), angle.new_ones(points.shape[0])
    rot = torch.stack((cosa, sina, zeros, -sina, cosa, zeros, zeros, zeros, ones), dim=1).view(-1, 3, 3)
    return torch.cat((torch.matmul(points[:, :, 0:3], rot), points[:, :, 3:]), dim=-1)


def boxes_to_corners_3d(boxes3d):
    template = boxes3d.new_tensor(([1, 1, -1], [1, -1, -1], [-1, -1, -1], [-1, 1, -1],
                                   [1, 1, 1], [1, -1, 1], [-1, -1, 1], [-1, 1, 1])) / 2
    corners3d = boxes3d[:, None, 3:6].repeat(1, 8, 1) * template[None, :, :]
    corners3d = rotate_points_along_z(corners3d.view(-1, 8, 3), boxes3d[:, 6]).view(-1, 8, 3)
    return corners3d + boxes3d[:, None, 0:3]


def smooth_l1(diff, beta):
    n = torch.abs(diff)
    return torch.where(n < beta, 0.5 * n ** 2 / beta, n - 0.5 * beta)


def get_corner_loss_lidar(pred, gt):
    pc, gc = boxes_to_corners_3d(pred), boxes_to_corners_3d(gt)
    gt_flip = gt.clone()
    gt_flip[:, 6] += np.pi
    gfc = boxes_to_corners_3d(gt_flip)
    d = torch.min(torch.norm(pc - gc, dim=2), torch.norm(pc - gfc, dim=2))
    return smooth_l1(d, 1.0).mean(dim=1)


def encode(boxes, anchors):  # ResidualCoder.encode_torch
    anchors, boxes = anchors.clone(), boxes.clone()
    anchors[:, 3:6] = torch.clamp_min(anchors[:, 3:6], 1e-5)
    boxes[:, 3:6] = torch.clamp_min(boxes[:, 3:6], 1e-5)
    xa, ya, za, dxa, dya, dza, ra = torch.split(anchors, 1, dim=-1)
    xg, yg, zg, dxg, dyg, dzg, rg = torch.split(boxes, 1, dim=-1)
    diag = torch.sqrt(dxa ** 2 + dya ** 2)
    return torch.cat([(xg - xa) / diag, (yg - ya) / diag, (zg - za) / dza, torch.log(dxg / dxa), torch.log(dyg / dya),
                      torch.log(dzg / dza), rg - ra], dim=-1)


def decode(codes, anchors):  # ResidualCoder.decode_torch
    xa, ya, za, dxa, dya, dza, ra = torch.split(anchors, 1, dim=-1)
    xt, yt, zt, dxt, dyt, dzt, rt = torch.split(codes, 1, dim=-1)
    diag = torch.sqrt(dxa ** 2 + dya ** 2)
    return torch.cat([xt * diag + xa, yt * diag + ya, zt * dza + za, torch.exp(dxt) * dxa, torch.exp(dyt) * dya,
                      torch.exp(dzt) * dza, rt + ra], dim=-1)


# ---------------- PVRCNNHead ----------------
class PVRCNNHead(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        mlps = [[cfg['C'] + 3] + list(m) for m in cfg['MLPS']]  # build_local_aggregation_module + use_xyz
        self.roi_grid_pool_layer = StackSAModuleMSG(cfg['POOL_RADIUS'], cfg['NSAMPLE'], mlps)
        G = cfg['GRID_SIZE']
        pre = G * G * G * sum(m[-1] for m in cfg['MLPS'])
        layers = []
        for k, w in enumerate(cfg['SHARED_FC']):
            layers += [nn.Conv1d(pre, w, kernel_size=1, bias=False), nn.BatchNorm1d(w), nn.ReLU()]
            pre = w
            if k != len(cfg['SHARED_FC']) - 1 and cfg['DP_RATIO'] > 0:
                layers.append(nn.Dropout(cfg['DP_RATIO']))
        self.shared_fc_layer = nn.Sequential(*layers)
        self.cls_layers = self.make_fc_layers(pre, 1, cfg['CLS_FC'])
        self.reg_layers = self.make_fc_layers(pre, 7, cfg['REG_FC'])

    def make_fc_layers(self, c, out, fc_list):
        layers = []
        for k, w in enumerate(fc_list):
            layers += [nn.Conv1d(c, w, kernel_size=1, bias=False), nn.BatchNorm1d(w), nn.ReLU()]
            c = w
            if self.cfg['DP_RATIO'] >= 0 and k == 0:
                layers.append(nn.Dropout(self.cfg['DP_RATIO']))
        layers.append(nn.Conv1d(c, out, kernel_size=1, bias=True))
        return nn.Sequential(*layers)

    @staticmethod
    def get_global_grid_points_of_roi(rois, G):
        """rois (n, 7) float32 -> (n, G^3, 3) float32, as upstream (nonzero order, rotate, + centre)."""
        n = rois.shape[0]
        dense_idx = rois.new_ones((G, G, G)).nonzero().repeat(n, 1, 1).float()
        size = rois[:, 3:6]
        local = (dense_idx + 0.5) / G * size.unsqueeze(dim=1) - (size.unsqueeze(dim=1) / 2)
        glob = rotate_points_along_z(local.clone(), rois[:, 6]).squeeze(dim=1)
        return glob + rois[:, 0:3].clone().unsqueeze(dim=1)

    def forward(self, rois, point_coords, point_features):
        B, G = rois.shape[0], self.cfg['GRID_SIZE']
        grid = self.get_global_grid_points_of_roi(rois.view(-1, 7).float(), G)  # float32, as on the GPU
        xyz = point_coords[:, 1:4].float()
        xyz_cnt = [int((point_coords[:, 0] == k).sum()) for k in range(B)]
        new_xyz = grid.view(-1, 3)
        new_cnt = [grid.shape[0] // B * G ** 3] * B
        pooled, _ = self.roi_grid_pool_layer(xyz, xyz_cnt, new_xyz, new_cnt, point_features)
        pooled = pooled.view(-1, G ** 3, pooled.shape[-1])
        n = pooled.shape[0]
        pooled = pooled.permute(0, 2, 1).contiguous().view(n, -1, G, G, G)
        shared = self.shared_fc_layer(pooled.view(n, -1, 1))
        cls = self.cls_layers(shared).transpose(1, 2).contiguous().squeeze(dim=1)
        reg = self.reg_layers(shared).transpose(1, 2).contiguous().squeeze(dim=1)
        return grid, pooled.view(n, -1), shared.view(n, -1), cls, reg


def losses(rois, cls, reg, labels, reg_valid, gt_canonical, gt_src):
    """roi_head_template get_box_cls_layer_loss + get_box_reg_layer_loss (weights 1)."""
    bce = F.binary_cross_entropy(torch.sigmoid(cls.view(-1)), labels, reduction='none')
    valid = (labels >= 0).double()
    loss_cls = (bce * valid).sum() / torch.clamp(valid.sum(), min=1.0)
    n = reg.shape[0]
    fg = reg_valid > 0
    fg_sum = int(fg.sum())
    anchor = rois.view(-1, 7).clone().detach()
    anchor[:, 0:3] = 0
    anchor[:, 6] = 0
    targets = encode(gt_canonical, anchor)
    loss_reg = (smooth_l1(reg - targets, 1.0 / 9.0).view(n, -1) * fg.unsqueeze(-1).double()).sum() / max(fg_sum, 1)
    fg_rois = rois.view(-1, 7)[fg]
    anchors = fg_rois.clone().detach()
    anchors[:, 0:3] = 0
    boxes = decode(reg[fg], anchors)
    boxes = rotate_points_along_z(boxes.unsqueeze(dim=1), fg_rois[:, 6]).squeeze(dim=1)
    boxes[:, 0:3] += fg_rois[:, 0:3]
    loss_corner = get_corner_loss_lidar(boxes, gt_src[fg]).mean()
    return loss_cls, loss_reg, loss_corner


def generate_predicted_boxes(rois, reg):
    local = rois.view(-1, 7).clone().detach()
    local[:, 0:3] = 0
    boxes = decode(reg, local)
    boxes = rotate_points_along_z(boxes.unsqueeze(dim=1), rois.view(-1, 7)[:, 6]).squeeze(dim=1)
    boxes[:, 0:3] += rois.view(-1, 7)[:, 0:3]
    return boxes


def seeded_state(net, g):
    """Non-trivial float32-rounded weights: convs N(0, 2 / fan_in), BN affine and statistics off the identity."""
    sd = {}
    for name, t in net.state_dict().items():
        if name.endswith('num_batches_tracked'):
            v = torch.zeros((), dtype=torch.int64)
        elif name.endswith('running_mean'):
            v = 0.1 * torch.randn(t.shape, generator=g, dtype=torch.float64)
        elif name.endswith('running_var'):
            v = 0.7 + 0.6 * torch.rand(t.shape, generator=g, dtype=torch.float64)
        elif t.dim() == 1 and name.endswith('weight'):
            v = 0.8 + 0.4 * torch.rand(t.shape, generator=g, dtype=torch.float64)
        elif t.dim() == 1:
            v = 0.1 * torch.randn(t.shape, generator=g, dtype=torch.float64)
        else:
            v = math.sqrt(2.0 / (t.numel() // t.shape[0])) * torch.randn(t.shape, generator=g, dtype=torch.float64)
        sd[name] = v if v.dtype == torch.int64 else v.float().double()
    return sd


def make_case(g):
    """ROIs (B, R, 7) with headings all round, keypoints around them (one ROI far from every keypoint:
    empty balls), features, IoU labels, reg-valid flags and GT (world and canonical)."""
    B, R = CFG['B'], CFG['R']
    u = torch.rand(B, R, 7, generator=g, dtype=torch.float64)
    lo = torch.tensor([-6, -6, -1, 2.5, 1.2, 1.2, -math.pi], dtype=torch.float64)
    hi = torch.tensor([6, 6, 0.5, 4.5, 2.2, 1.8, math.pi], dtype=torch.float64)
    rois = (lo + u * (hi - lo)).float().double()
    rois[1, 2, 0:3] = torch.tensor([40.0, 40.0, 0.0])  # no keypoint within 1.6 m of its grid
    coords = []
    for b, n in enumerate(CFG['KEYPOINTS']):
        rr = rois[b, torch.arange(n) % 2]  # around the first two ROIs of each frame
        p = rr[:, 0:3] + torch.randn(n, 3, generator=g, dtype=torch.float64) * (0.4 * rr[:, 3:6] + 0.2)
        coords.append(torch.cat([torch.full((n, 1), float(b), dtype=torch.float64), p], dim=1))
    coords = torch.cat(coords, 0).float().double()
    feats = torch.randn(coords.shape[0], CFG['C'], generator=g, dtype=torch.float64).float().double()
    n = B * R
    labels = torch.rand(n, generator=g, dtype=torch.float64).float().double()
    labels[1] = 0.0
    labels[2] = 1.0
    reg_valid = torch.tensor([1, 1, 0, 1, 0, 1], dtype=torch.int64)
    flat = rois.view(-1, 7)
    gt_src = flat + torch.randn(n, 7, generator=g, dtype=torch.float64) * torch.tensor([0.3, 0.3, 0.1, 0.2, 0.1, 0.1, 0.2],
                                                                                      dtype=torch.float64)
    gt_src[3, 6] += math.pi  # a GT facing the other way: the flipped corners match
    gt_src = gt_src.float().double()
    # proposal_target_layer canonical transform
    can = gt_src.clone()
    can[:, 0:3] -= flat[:, 0:3]
    ry = flat[:, 6] % (2 * np.pi)
    can = rotate_points_along_z(can.view(-1, 1, 7), -ry).view(-1, 7)
    h = (can[:, 6] - ry) % (2 * np.pi)
    opp = (h > np.pi * 0.5) & (h < np.pi * 1.5)
    h[opp] = (h[opp] + np.pi) % (2 * np.pi)
    h[h > np.pi] -= np.pi * 2
    can[:, 6] = torch.clamp(h, min=-np.pi / 2, max=np.pi / 2)
    can = can.float().double()
    return rois, coords, feats, labels, reg_valid, gt_src, can


def main():
    out_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), '..', 'data', 'golden',
                                                                   'pvrcnn_head.lsfckp')
    g = torch.Generator().manual_seed(SEED)
    head = PVRCNNHead(CFG).double()
    init = seeded_state(head, g)
    rois, coords, feats, labels, reg_valid, gt_src, can = make_case(g)
    probe = torch.randn(CFG['B'] * CFG['R'], CFG['SHARED_FC'][-1], generator=g, dtype=torch.float64).float().double()
    t = [('cfg/ints', np.array([CFG['C'], CFG['GRID_SIZE'], CFG['B'], CFG['R']], np.int64)),
         ('cfg/SHARED_FC', np.array(CFG['SHARED_FC'], np.int64)), ('cfg/CLS_FC', np.array(CFG['CLS_FC'], np.int64)),
         ('cfg/REG_FC', np.array(CFG['REG_FC'], np.int64)), ('cfg/NSAMPLE', np.array(CFG['NSAMPLE'], np.int64)),
         ('cfg/POOL_RADIUS', np.array(CFG['POOL_RADIUS'], np.float64)),
         ('cfg/MLPS/0', np.array(CFG['MLPS'][0], np.int64)), ('cfg/MLPS/1', np.array(CFG['MLPS'][1], np.int64)),
         ('in/rois', rois.float().numpy()), ('in/point_coords', coords.float().numpy()),
         ('in/point_features', feats.float().numpy()), ('in/cls_labels', labels.float().numpy()),
         ('in/reg_valid', reg_valid.numpy()), ('in/gt_of_rois', gt_src.float().numpy()),
         ('in/gt_canonical', can.float().numpy()), ('in/probe', probe.float().numpy())]
    t += [('init/roi_head.' + k, v.clone().numpy() if v.dtype == torch.int64 else v.float().numpy())
          for k, v in init.items()]
    for mode in ('train', 'eval'):
        head.load_state_dict(init)
        head.train(mode == 'train')
        f = feats.clone().requires_grad_(True)
        grid, pooled, shared, cls, reg = head(rois, coords, f)
        lc, lr, lk = losses(rois, cls, reg, labels, reg_valid, can, gt_src)
        total = lc + lr + lk + (shared * probe).sum()
        head.zero_grad()
        total.backward()
        p = mode + '/'
        t += [(p + 'out/grid_points', grid.float().numpy()), (p + 'out/pooled_features', pooled.detach().float().numpy()),
              (p + 'out/shared_features', shared.detach().float().numpy()), (p + 'out/rcnn_cls', cls.detach().float().numpy()),
              (p + 'out/rcnn_reg', reg.detach().float().numpy()),
              (p + 'out/boxes', generate_predicted_boxes(rois, reg.detach()).float().numpy()),
              (p + 'loss/rcnn_loss_cls', np.array(lc.item())), (p + 'loss/rcnn_loss_reg', np.array(lr.item())),
              (p + 'loss/rcnn_loss_corner', np.array(lk.item())), (p + 'total', np.array(total.item())),
              (p + 'grad/point_features', f.grad.float().numpy())]
        t += [(p + 'grad/roi_head.' + k, v.grad.float().numpy()) for k, v in head.named_parameters()]
        if mode == 'train':
            t += [('train/state/roi_head.' + k, v.clone().numpy() if v.dtype == torch.int64 else v.float().numpy())
                  for k, v in head.state_dict().items() if 'running' in k or 'num_batches' in k]
    text = [('about', 'tools/record_golden_pvrcnn_head.py seed %d, torch %s' % (SEED, torch.__version__))]
    write_container(out_path, t, text)
    print('wrote %s (%d bytes, %d tensors)' % (out_path, os.path.getsize(out_path), len(t)))


if __name__ == '__main__':
    main()
