#!/usr/bin/python3
# Records the golden reference of the dense part of SECOND (docs/DEVELOPING.md, golden tests):
# OpenPCDet's BaseBEVBackbone (pcdet/models/backbones_2d/base_bev_backbone.py), AnchorHeadSingle
# (dense_heads/anchor_head_single.py + anchor_head_template.py losses), the anchor generator and
# AxisAlignedTargetAssigner, adam_onecycle, and ST3D's SECONDHead (roi_heads/second_head.py),
# rewritten in plain torch on a reduced grid, run in float64 on float32-rounded seeded weights. Writes
# data/golden/bev_head.lsfckp in lsf3d's checkpoint container (docs/checkpoint.md) so the C++ test
# (tests/golden) reads it with nn::checkpoint_read, no Python. Usage: tools/record_golden.py [OUT]
# Needs Debian's python3-torch (hence /usr/bin/python3). See data/golden/README.md for the entries.
import math
import os
import struct
import sys
import zlib

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

# ---------------- reduced configuration (KITTI structure, small channels, 16 x 16 BEV map) ----------------
B, C_IN, H, W = 2, 8, 16, 16
BEV = dict(LAYER_NUMS=[1, 2], LAYER_STRIDES=[1, 2], NUM_FILTERS=[8, 16], UPSAMPLE_STRIDES=[1, 2],
           NUM_UPSAMPLE_FILTERS=[8, 8])
ROTATIONS = [0.0, 1.57]           # one class (Car), one size, two rotations: A = 2 anchors per location
NUM_CLASS, NUM_DIR_BINS, DIR_OFFSET, DIR_LIMIT_OFFSET = 1, 2, 0.78539, 0.0
LOSS_WEIGHTS = dict(cls_weight=1.0, loc_weight=2.0, dir_weight=0.2, code_weights=[1.0] * 7)
OPT = dict(LR=0.01, WEIGHT_DECAY=0.01, MOMS=[0.95, 0.85], DIV_FACTOR=10.0, PCT_START=0.4, GRAD_NORM_CLIP=5.0)  # 5, not 10: clips steps 0-2
STEPS = 8
SEED = 20261212


# ---------------- the modules, as OpenPCDet writes them ----------------
class BaseBEVBackbone(nn.Module):
    def __init__(self, cfg, input_channels):
        super().__init__()
        nums, strides, filters = cfg['LAYER_NUMS'], cfg['LAYER_STRIDES'], cfg['NUM_FILTERS']
        up_strides, up_filters = cfg['UPSAMPLE_STRIDES'], cfg['NUM_UPSAMPLE_FILTERS']
        c_in_list = [input_channels, *filters[:-1]]
        self.blocks, self.deblocks = nn.ModuleList(), nn.ModuleList()
        for idx in range(len(nums)):
            cur = [nn.ZeroPad2d(1),
                   nn.Conv2d(c_in_list[idx], filters[idx], kernel_size=3, stride=strides[idx], padding=0, bias=False),
                   nn.BatchNorm2d(filters[idx], eps=1e-3, momentum=0.01), nn.ReLU()]
            for _ in range(nums[idx]):
                cur.extend([nn.Conv2d(filters[idx], filters[idx], kernel_size=3, padding=1, bias=False),
                            nn.BatchNorm2d(filters[idx], eps=1e-3, momentum=0.01), nn.ReLU()])
            self.blocks.append(nn.Sequential(*cur))
            s = up_strides[idx]
            assert s >= 1
            self.deblocks.append(nn.Sequential(
                nn.ConvTranspose2d(filters[idx], up_filters[idx], s, stride=s, bias=False),
                nn.BatchNorm2d(up_filters[idx], eps=1e-3, momentum=0.01), nn.ReLU()))
        self.num_bev_features = sum(up_filters)

    def forward(self, spatial_features):
        ups, blocks, x = [], [], spatial_features
        for i in range(len(self.blocks)):
            x = self.blocks[i](x)
            blocks.append(x)  # data_dict['spatial_features_%dx' % stride]
            ups.append(self.deblocks[i](x))
        return torch.cat(ups, dim=1) if len(ups) > 1 else ups[0], blocks


class AnchorHeadSingle(nn.Module):
    def __init__(self, input_channels, num_anchors_per_location, num_class):
        super().__init__()
        a = num_anchors_per_location
        self.conv_cls = nn.Conv2d(input_channels, a * num_class, kernel_size=1)
        self.conv_box = nn.Conv2d(input_channels, a * 7, kernel_size=1)
        self.conv_dir_cls = nn.Conv2d(input_channels, a * NUM_DIR_BINS, kernel_size=1)

    def forward(self, x):  # outputs (B, H, W, A*C) as OpenPCDet's data_dict / forward_ret_dict
        return (self.conv_cls(x).permute(0, 2, 3, 1).contiguous(), self.conv_box(x).permute(0, 2, 3, 1).contiguous(),
                self.conv_dir_cls(x).permute(0, 2, 3, 1).contiguous())


class Net(nn.Module):  # the OpenPCDet module names: backbone_2d, dense_head
    def __init__(self):
        super().__init__()
        self.backbone_2d = BaseBEVBackbone(BEV, C_IN)
        self.dense_head = AnchorHeadSingle(self.backbone_2d.num_bev_features, len(ROTATIONS), NUM_CLASS)

    def forward(self, x):
        f2d, blocks = self.backbone_2d(x)
        cls, box, d = self.dense_head(f2d)
        return dict(spatial_features_2d=f2d, spatial_features_1x=blocks[0], spatial_features_2x=blocks[1],
                    cls_preds=cls, box_preds=box, dir_cls_preds=d)


def seeded_state(net, g):
    """Deterministic, non-trivial weights (rounded to float32): He-scaled convs, BN affine and running stats
    away from the identity, head biases around OpenPCDet's prior."""
    sd = {}
    for name, t in net.state_dict().items():
        if name.endswith('num_batches_tracked'):
            v = torch.zeros((), dtype=torch.int64)
        elif name.endswith('running_mean'):
            v = 0.1 * torch.randn(t.shape, generator=g, dtype=torch.float64)
        elif name.endswith('running_var'):
            v = 0.7 + 0.6 * torch.rand(t.shape, generator=g, dtype=torch.float64)
        elif t.dim() == 1 and 'dense_head' not in name:  # BN weight / bias
            v = (0.8 + 0.4 * torch.rand(t.shape, generator=g, dtype=torch.float64)) if name.endswith('weight') \
                else 0.1 * torch.randn(t.shape, generator=g, dtype=torch.float64)
        elif 'dense_head' in name:
            v = 0.1 * torch.randn(t.shape, generator=g, dtype=torch.float64)
            if name == 'dense_head.conv_cls.bias':
                v = v - math.log((1 - 0.01) / 0.01)
        else:  # conv / deconv weight: fan-in = receptive inputs per output element
            k = t.shape[2] * t.shape[3]
            fan_in = t.shape[0] if 'deblocks' in name else t.shape[1] * k  # ConvTranspose k = s: one tap each
            v = math.sqrt(2.0 / fan_in) * torch.randn(t.shape, generator=g, dtype=torch.float64)
        sd[name] = v if v.dtype == torch.int64 else v.float().double()
    return sd


# ---------------- losses (anchor_head_template.py) ----------------
def limit_period(v, offset, period):
    return v - torch.floor(v / period + offset) * period


def rpn_loss(out, labels, reg_targets, anchor_rot):
    """get_cls_layer_loss + get_box_reg_layer_loss with OpenPCDet's loss utils. labels (B, N) i64,
    reg_targets (B, N, 7), anchor_rot (N). Returns (total, cls, loc, dir)."""
    bs = labels.shape[0]
    lw = LOSS_WEIGHTS
    cls_preds = out['cls_preds'].view(bs, -1, NUM_CLASS)
    box_preds = out['box_preds'].view(bs, -1, 7)
    dir_preds = out['dir_cls_preds'].view(bs, -1, NUM_DIR_BINS)
    positives, negatives = labels > 0, labels == 0
    cls_weights = (negatives * 1.0 + positives * 1.0).double()
    reg_weights = positives.double()
    pos_normalizer = positives.sum(1, keepdim=True).double()
    reg_weights /= torch.clamp(pos_normalizer, min=1.0)
    cls_weights /= torch.clamp(pos_normalizer, min=1.0)
    cls_targets = (labels * (labels >= 0).long()).unsqueeze(-1)
    one_hot = torch.zeros(*cls_targets.shape[:2], NUM_CLASS + 1, dtype=torch.float64)
    one_hot.scatter_(-1, cls_targets, 1.0)
    one_hot = one_hot[..., 1:]
    # SigmoidFocalClassificationLoss(alpha 0.25, gamma 2)
    p = torch.sigmoid(cls_preds)
    alpha_w = one_hot * 0.25 + (1 - one_hot) * 0.75
    pt = one_hot * (1.0 - p) + (1.0 - one_hot) * p
    bce = torch.clamp(cls_preds, min=0) - cls_preds * one_hot + torch.log1p(torch.exp(-torch.abs(cls_preds)))
    cls_loss = (alpha_w * pt.pow(2.0) * bce * cls_weights.unsqueeze(-1)).sum() / bs * lw['cls_weight']
    # add_sin_difference + WeightedSmoothL1Loss(beta 1/9, code weights)
    rad_p = torch.sin(box_preds[..., 6:7]) * torch.cos(reg_targets[..., 6:7])
    rad_t = torch.cos(box_preds[..., 6:7]) * torch.sin(reg_targets[..., 6:7])
    bp = torch.cat([box_preds[..., :6], rad_p], dim=-1)
    bt = torch.cat([reg_targets[..., :6], rad_t], dim=-1)
    diff = (bp - bt) * torch.tensor(lw['code_weights'], dtype=torch.float64)
    n = torch.abs(diff)
    beta = 1.0 / 9.0
    sl1 = torch.where(n < beta, 0.5 * n ** 2 / beta, n - 0.5 * beta)
    loc_loss = (sl1 * reg_weights.unsqueeze(-1)).sum() / bs * lw['loc_weight']
    # get_direction_target + WeightedCrossEntropyLoss
    rot_gt = reg_targets[..., 6] + anchor_rot.unsqueeze(0)
    off = limit_period(rot_gt - DIR_OFFSET, DIR_LIMIT_OFFSET, 2 * math.pi)
    dir_t = torch.clamp(torch.floor(off / (2 * math.pi / NUM_DIR_BINS)).long(), min=0, max=NUM_DIR_BINS - 1)
    w = positives.double()
    w /= torch.clamp(w.sum(-1, keepdim=True), min=1.0)
    ce = F.cross_entropy(dir_preds.permute(0, 2, 1), dir_t, reduction='none')
    dir_loss = (ce * w).sum() / bs * lw['dir_weight']
    return cls_loss + loc_loss + dir_loss, cls_loss, loc_loss, dir_loss


def fixed_targets(g, n_anchors):
    """Per frame: ~3% positives (frame 1 fewer), ~6% ignored, the rest background; codes for positives."""
    labels = torch.zeros(B, n_anchors, dtype=torch.int64)
    reg = torch.zeros(B, n_anchors, 7, dtype=torch.float64)
    for b, (npos, nign) in enumerate([(16, 32), (5, 20)]):
        perm = torch.randperm(n_anchors, generator=g)
        labels[b, perm[:npos]] = 1
        labels[b, perm[npos:npos + nign]] = -1
        codes = 0.3 * torch.randn(npos, 7, generator=g, dtype=torch.float64)
        codes[:, 6] = (torch.rand(npos, generator=g, dtype=torch.float64) * 2 - 1) * math.pi
        reg[b, perm[:npos]] = codes.float().double()
    return labels, reg


# ---------------- anchors and target assignment (anchor_generator.py, axis_aligned_target_assigner.py) ----------------
ANCHOR = dict(size=[3.9, 1.6, 1.56], bottom=-1.78, matched=0.6, unmatched=0.45, stride=8)
VOXEL = 0.1  # point-cloud range [0, -H*0.4, -3, W*0.8, H*0.4, 1] at 0.1 m: grid 8W x 8H, feature map W x H


def generate_anchors(size=None, bottom=None):
    """AnchorGenerator.generate_anchors, align_center False, one size: (1, H, W, 1, A, 7) = (z, y, x, size, rot)."""
    size = ANCHOR['size'] if size is None else size
    bottom = ANCHOR['bottom'] if bottom is None else bottom
    rng = [0.0, -0.4 * H, -3.0, 0.8 * W, 0.4 * H, 1.0]
    xs = torch.arange(rng[0], rng[3] + 1e-5, step=(rng[3] - rng[0]) / (W - 1), dtype=torch.float64)
    ys = torch.arange(rng[1], rng[4] + 1e-5, step=(rng[4] - rng[1]) / (H - 1), dtype=torch.float64)
    zs = torch.tensor([bottom], dtype=torch.float64)
    assert len(xs) == W and len(ys) == H
    gx, gy, gz = torch.meshgrid([xs, ys, zs], indexing='ij')
    a = torch.stack((gx, gy, gz), dim=-1)[:, :, :, None, :]                        # (x, y, z, 1, 3)
    sz = torch.tensor(size, dtype=torch.float64).view(1, 1, 1, 1, 3).repeat(W, H, 1, 1, 1)
    a = torch.cat((a, sz), dim=-1)[:, :, :, :, None, :].repeat(1, 1, 1, 1, len(ROTATIONS), 1)
    rot = torch.tensor(ROTATIONS, dtype=torch.float64).view(1, 1, 1, 1, -1, 1).repeat(W, H, 1, 1, 1, 1)
    a = torch.cat((a, rot), dim=-1).permute(2, 1, 0, 3, 4, 5).contiguous()          # (z, y, x, size, rot, 7)
    a[..., 2] += a[..., 5] / 2
    return a.float().double()  # lsf3d and OpenPCDet keep anchors in float32


# KITTI's three classes (OpenPCDet kitti_models/second.yaml): size, bottom height, matched, unmatched
KITTI_CLASSES = [('Car', [3.9, 1.6, 1.56], -1.78, 0.6, 0.45), ('Pedestrian', [0.8, 0.6, 1.73], -0.6, 0.5, 0.35),
                 ('Cyclist', [1.76, 0.6, 1.73], -0.6, 0.5, 0.35)]


def nearest_bev_iou(a, b):
    """box_utils.boxes3d_nearest_bev_iou: axis-aligned BEV boxes (dims swapped past 45 degrees), plain IoU."""
    def aligned(x):
        rot = limit_period(x[:, 6], 0.5, math.pi).abs()
        dims = torch.where(rot[:, None] < math.pi / 4, x[:, [3, 4]], x[:, [4, 3]])
        return torch.cat((x[:, 0:2] - dims / 2, x[:, 0:2] + dims / 2), dim=1)
    a, b = aligned(a), aligned(b)
    x_len = torch.clamp_min(torch.min(a[:, 2, None], b[None, :, 2]) - torch.max(a[:, 0, None], b[None, :, 0]), 0)
    y_len = torch.clamp_min(torch.min(a[:, 3, None], b[None, :, 3]) - torch.max(a[:, 1, None], b[None, :, 1]), 0)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    inter = x_len * y_len
    return inter / torch.clamp_min(area_a[:, None] + area_b[None, :] - inter, 1e-6)


def encode(boxes, anchors):
    """ResidualCoder.encode_torch (code size 7, no sin/cos)."""
    anchors, boxes = anchors.clone(), boxes.clone()
    anchors[:, 3:6] = torch.clamp_min(anchors[:, 3:6], 1e-5)
    boxes[:, 3:6] = torch.clamp_min(boxes[:, 3:6], 1e-5)
    xa, ya, za, dxa, dya, dza, ra = torch.split(anchors, 1, dim=-1)
    xg, yg, zg, dxg, dyg, dzg, rg = torch.split(boxes, 1, dim=-1)
    diag = torch.sqrt(dxa ** 2 + dya ** 2)
    return torch.cat([(xg - xa) / diag, (yg - ya) / diag, (zg - za) / dza, torch.log(dxg / dxa), torch.log(dyg / dya),
                      torch.log(dzg / dza), rg - ra], dim=-1)


def assign_targets_single(anchors, gt_boxes, gt_classes, matched=ANCHOR['matched'], unmatched=ANCHOR['unmatched']):
    """AxisAlignedTargetAssigner.assign_targets_single, POS_FRACTION -1, MATCH_HEIGHT False."""
    n, g = anchors.shape[0], gt_boxes.shape[0]
    labels = -torch.ones(n, dtype=torch.int64)
    if g > 0:
        ov = nearest_bev_iou(anchors, gt_boxes)
        a2g_arg = ov.argmax(dim=1)
        a2g_max = ov[torch.arange(n), a2g_arg]
        g2a_arg = ov.argmax(dim=0)
        g2a_max = ov[g2a_arg, torch.arange(g)]
        g2a_max[g2a_max == 0] = -1
        with_max = (ov == g2a_max).nonzero()[:, 0]
        force = a2g_arg[with_max]
        labels[with_max] = gt_classes[force]
        pos = a2g_max >= matched
        labels[pos] = gt_classes[a2g_arg[pos]]
        bg = (a2g_max < unmatched).nonzero()[:, 0]
    fg = (labels > 0).nonzero()[:, 0]
    if g == 0:
        labels[:] = 0
    else:
        labels[bg] = 0
        labels[with_max] = gt_classes[force]
    reg = torch.zeros(n, 7, dtype=torch.float64)
    if g > 0:
        reg[fg, :] = encode(gt_boxes[a2g_arg[fg], :], anchors[fg, :])
    return labels, reg, (labels > 0).double()


def assignment_frames(g):
    """Three frames: five cars in generic poses, a car outside the range next to one inside, an empty frame."""
    def cars(k, x0, x1, y0, y1):
        b = torch.rand(k, 7, generator=g, dtype=torch.float64)
        lo = torch.tensor([x0, y0, -1.3, 3.4, 1.45, 1.35, -math.pi], dtype=torch.float64)
        hi = torch.tensor([x1, y1, -0.7, 4.6, 1.9, 1.75, math.pi], dtype=torch.float64)
        return (lo + b * (hi - lo)).float().double()
    return [cars(5, 0.5, 0.8 * W - 0.5, -0.4 * H + 0.5, 0.4 * H - 0.5),
            torch.cat([cars(1, 0.8 * W + 3, 0.8 * W + 6, -1.0, 1.0), cars(1, 3.0, 6.0, -2.0, 2.0)]),
            torch.zeros(0, 7, dtype=torch.float64)]


def record_assignment(g, t):
    anchors = generate_anchors().view(-1, 7)
    t.append(('assign/anchors', f32(anchors)))
    frames = assignment_frames(g)
    rows = [assign_targets_single(anchors, b, torch.ones(b.shape[0], dtype=torch.int64)) for b in frames]
    for i, b in enumerate(frames):
        t.append(('assign/gt_boxes/%d' % i, f32(b.reshape(-1, 7))))
    t += [('assign/labels', torch.stack([r[0] for r in rows]).to(torch.int32).numpy()),
          ('assign/reg_targets', f32(torch.stack([r[1] for r in rows]))),
          ('assign/reg_weights', f32(torch.stack([r[2] for r in rows])))]
    return [int((r[0] > 0).sum()) for r in rows], [int((r[0] < 0).sum()) for r in rows]


def assign_targets_multiclass(gt_boxes, gt_classes):
    """AxisAlignedTargetAssigner.assign_targets (not multihead): each class assigned on its own anchors with
    its own thresholds, then concatenated per location: (y, x, class, rotation) order."""
    labels, regs, weights = [], [], []
    for ci, (name, size, bottom, matched, unmatched) in enumerate(KITTI_CLASSES):
        anchors = generate_anchors(size, bottom)
        fms = anchors.shape[:3]
        mask = gt_classes == ci + 1
        l, r, w = assign_targets_single(anchors.view(-1, 7), gt_boxes[mask], gt_classes[mask], matched, unmatched)
        labels.append(l.view(*fms, -1))
        regs.append(r.view(*fms, -1, 7))
        weights.append(w.view(*fms, -1))
    anchors = torch.cat([generate_anchors(c[1], c[2]) for c in KITTI_CLASSES], dim=-3).view(-1, 7)
    return anchors, torch.cat(labels, dim=-1).view(-1), torch.cat(regs, dim=-2).view(-1, 7), torch.cat(weights, -1).view(-1)


def record_assignment_multiclass(g, t):
    """Two frames of KITTI's 3 classes: cars, pedestrians and cyclists in generic poses; one frame of only
    pedestrians (Car and Cyclist anchors get no GT)."""
    def objs(k, cls, size_lo, size_hi):
        u = torch.rand(k, 7, generator=g, dtype=torch.float64)
        lo = torch.tensor([0.5, -0.4 * H + 0.5, -1.3, *size_lo, -math.pi], dtype=torch.float64)
        hi = torch.tensor([0.8 * W - 0.5, 0.4 * H - 0.5, -0.4, *size_hi, math.pi], dtype=torch.float64)
        return (lo + u * (hi - lo)).float().double(), torch.full((k,), cls, dtype=torch.int64)
    car, ped, cyc = ([3.4, 1.45, 1.35], [4.6, 1.9, 1.75]), ([0.5, 0.5, 1.5], [1.0, 0.8, 1.9]), \
        ([1.5, 0.5, 1.5], [2.0, 0.8, 1.9])
    frames = []
    for parts in [[(4, 1, car), (5, 2, ped), (4, 3, cyc)], [(6, 2, ped)]]:
        bs = [objs(k, c, *sz) for k, c, sz in parts]
        frames.append((torch.cat([b[0] for b in bs]), torch.cat([b[1] for b in bs])))
    rows = [assign_targets_multiclass(b, c) for b, c in frames]
    t.append(('assign3/anchors', f32(rows[0][0])))
    for i, (b, c) in enumerate(frames):
        t += [('assign3/gt_boxes/%d' % i, f32(b)), ('assign3/gt_labels/%d' % i, c.to(torch.int32).numpy())]
    t.append(('assign3/labels', torch.stack([r[1] for r in rows]).to(torch.int32).numpy()))
    for i, r in enumerate(rows):  # codes of the positives only (the other rows are zero; reg_weights = labels > 0)
        assert torch.equal(r[3], (r[1] > 0).double()) and not r[2][r[1] <= 0].any()
        t.append(('assign3/pos_reg_targets/%d' % i, f32(r[2][r[1] > 0])))
    return [[int((r[1] == k).sum()) for k in (1, 2, 3)] for r in rows]


# ---------------- SECONDHead (ST3D pcdet/models/roi_heads/second_head.py) ----------------
ROI = dict(C=4, H=16, W=16, GRID_SIZE=7, DOWNSAMPLE_RATIO=8, SHARED_FC=[16, 16], IOU_FC=[8, 8], DP_RATIO=0.0,
           R=6, rcnn_iou_weight=1.0)  # DP_RATIO 0: no dropout in shared_fc_layer, Dropout(0) after iou_layers.0


class SECONDHead(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        pre = cfg['GRID_SIZE'] ** 2 * cfg['C']
        layers = []
        for k, c in enumerate(cfg['SHARED_FC']):
            layers += [nn.Conv1d(pre, c, kernel_size=1, bias=False), nn.BatchNorm1d(c), nn.ReLU()]
            pre = c
            if k != len(cfg['SHARED_FC']) - 1 and cfg['DP_RATIO'] > 0:
                layers.append(nn.Dropout(cfg['DP_RATIO']))
        self.shared_fc_layer = nn.Sequential(*layers)
        layers = []  # make_fc_layers
        for k, c in enumerate(cfg['IOU_FC']):
            layers += [nn.Conv1d(pre, c, kernel_size=1, bias=False), nn.BatchNorm1d(c), nn.ReLU()]
            pre = c
            if cfg['DP_RATIO'] >= 0 and k == 0:
                layers.append(nn.Dropout(cfg['DP_RATIO']))
        layers.append(nn.Conv1d(pre, 1, kernel_size=1, bias=True))
        self.iou_layers = nn.Sequential(*layers)

    def roi_grid_pool(self, rois, features):
        """rois (B, R, 7), features (B, C, H, W) detached -> (B*R, C, G, G). ST3D calls affine_grid /
        grid_sample without align_corners (written for torch < 1.3, where that meant True); its theta
        normalises by (W - 1), i.e. align_corners True, which docs/detectors.md specifies."""
        cfg = self.cfg
        h, w = features.shape[2], features.shape[3]
        vx = vy = VOXEL
        ds = cfg['DOWNSAMPLE_RATIO']
        min_x, min_y = 0.0, -0.4 * H
        out = []
        for b in range(rois.shape[0]):
            r = rois[b]
            x1 = (r[:, 0] - r[:, 3] / 2 - min_x) / (vx * ds)
            x2 = (r[:, 0] + r[:, 3] / 2 - min_x) / (vx * ds)
            y1 = (r[:, 1] - r[:, 4] / 2 - min_y) / (vy * ds)
            y2 = (r[:, 1] + r[:, 4] / 2 - min_y) / (vy * ds)
            cosa, sina = torch.cos(r[:, 6]), torch.sin(r[:, 6])
            theta = torch.stack(((x2 - x1) / (w - 1) * cosa, (x2 - x1) / (w - 1) * (-sina), (x1 + x2 - w + 1) / (w - 1),
                                 (y2 - y1) / (h - 1) * sina, (y2 - y1) / (h - 1) * cosa, (y1 + y2 - h + 1) / (h - 1)),
                                dim=1).view(-1, 2, 3)
            g = cfg['GRID_SIZE']
            grid = F.affine_grid(theta, torch.Size((r.shape[0], features.shape[1], g, g)), align_corners=True)
            out.append(F.grid_sample(features[b].unsqueeze(0).expand(r.shape[0], -1, h, w), grid,
                                     align_corners=True))
        return torch.cat(out, dim=0)

    def forward(self, rois, features):
        pooled = self.roi_grid_pool(rois, features.detach())
        n = pooled.shape[0]
        shared = self.shared_fc_layer(pooled.view(n, -1, 1))
        iou = self.iou_layers(shared).transpose(1, 2).contiguous().squeeze(dim=1)  # (n, 1)
        return pooled, shared, iou


def rcnn_loss_iou(iou, labels):
    """get_box_iou_layer_loss, IOU_LOSS BinaryCrossEntropy: mean over labels >= 0."""
    flat, lab = iou.view(-1), labels.view(-1)
    bce = F.binary_cross_entropy_with_logits(flat, lab, reduction='none')
    valid = (lab >= 0).double()
    return (bce * valid).sum() / torch.clamp(valid.sum(), min=1.0) * ROI['rcnn_iou_weight']


def record_second_head(g, t):
    head = SECONDHead(ROI).double()
    sd = {}
    for name, v in head.state_dict().items():
        if name.endswith('num_batches_tracked'):
            sd[name] = torch.zeros((), dtype=torch.int64)
        elif name.endswith('running_mean'):
            sd[name] = (0.1 * torch.randn(v.shape, generator=g, dtype=torch.float64)).float().double()
        elif name.endswith('running_var'):
            sd[name] = (0.7 + 0.6 * torch.rand(v.shape, generator=g, dtype=torch.float64)).float().double()
        elif v.dim() == 1 and not name.startswith('iou_layers.%d' % (len(head.iou_layers) - 1)):  # BN affine
            sd[name] = ((0.8 + 0.4 * torch.rand(v.shape, generator=g, dtype=torch.float64)) if name.endswith('weight')
                        else 0.1 * torch.randn(v.shape, generator=g, dtype=torch.float64)).float().double()
        else:  # Conv1d weights (xavier-like scale), last bias
            fan = v.shape[1] if v.dim() == 3 else 1
            sd[name] = (math.sqrt(2.0 / fan) * torch.randn(v.shape, generator=g, dtype=torch.float64)).float().double()
    feats = torch.randn(2, ROI['C'], ROI['H'], ROI['W'], generator=g, dtype=torch.float64).float().double()
    u = torch.rand(2, ROI['R'], 7, generator=g, dtype=torch.float64)  # ROIs, some reaching past the map edge
    lo = torch.tensor([-1.0, -0.4 * H - 1.0, -1.5, 2.5, 1.2, 1.2, -math.pi], dtype=torch.float64)
    hi = torch.tensor([0.8 * W + 1.0, 0.4 * H + 1.0, -0.5, 5.0, 2.4, 1.8, math.pi], dtype=torch.float64)
    rois = (lo + u * (hi - lo)).float().double()
    labels = torch.rand(2 * ROI['R'], generator=g, dtype=torch.float64).float().double()
    labels[[1, 7]] = -1.0  # ignored
    shared_probe = torch.randn(2 * ROI['R'], ROI['SHARED_FC'][-1], 1, generator=g, dtype=torch.float64).float().double()
    t += [('roi/cfg', np.array([ROI['C'], ROI['H'], ROI['W'], ROI['GRID_SIZE'], ROI['DOWNSAMPLE_RATIO'], ROI['R']],
                               dtype=np.int64)),
          ('roi/cfg/SHARED_FC', np.array(ROI['SHARED_FC'], dtype=np.int64)),
          ('roi/cfg/IOU_FC', np.array(ROI['IOU_FC'], dtype=np.int64)),
          ('roi/features', f32(feats)), ('roi/rois', f32(rois)), ('roi/labels', f32(labels)),
          ('roi/probe/shared_features', f32(shared_probe))]
    t += [('roi/init/roi_head.' + k, v.clone().numpy() if v.dtype == torch.int64 else f32(v)) for k, v in sd.items()]
    for mode in ['train', 'eval']:
        head.load_state_dict(sd)
        head.train(mode == 'train')
        head.zero_grad()
        pooled, shared, iou = head(rois, feats)
        loss_iou = rcnn_loss_iou(iou, labels)
        total = loss_iou + (shared * shared_probe).sum()
        total.backward()
        t += [('roi/%s/out/pooled_features' % mode, f32(pooled)), ('roi/%s/out/shared_features' % mode, f32(shared)),
              ('roi/%s/out/rcnn_iou' % mode, f32(iou)), ('roi/%s/rcnn_loss_iou' % mode, np.array(loss_iou.item())),
              ('roi/%s/total' % mode, np.array(total.item()))]
        t += [('roi/%s/grad/roi_head.%s' % (mode, n), f32(p.grad)) for n, p in head.named_parameters()]
        if mode == 'train':
            t += [('roi/train/state/roi_head.' + k, v.clone().numpy() if v.dtype == torch.int64 else f32(v))
                  for k, v in head.state_dict().items() if 'running' in k or 'num_batches' in k]


# ---------------- adam_onecycle (fastai_optim.OptimWrapper + learning_schedules_fastai.OneCycle) ----------------
def annealing_cos(start, end, pct):
    return end + (start - end) / 2.0 * (math.cos(math.pi * pct) + 1)


def onecycle(step, total):
    """(lr, mom) of OpenPCDet's OneCycle.step(step): LRSchedulerStep phases with int(start * total) bounds."""
    lr_max, low = OPT['LR'], OPT['LR'] / OPT['DIV_FACTOR']
    m0, m1 = OPT['MOMS']
    s1 = int(OPT['PCT_START'] * total)
    if step >= s1:
        pct = (step - s1) / (total - s1)
        return annealing_cos(lr_max, low / 1e4, pct), annealing_cos(m1, m0, pct)
    pct = step / s1
    return annealing_cos(low, lr_max, pct), annealing_cos(m0, m1, pct)


def trajectory(net, x, labels, reg, anchor_rot):
    params = list(net.parameters())
    opt = torch.optim.Adam(params, lr=OPT['LR'], betas=(0.9, 0.99), weight_decay=0)
    rows = []
    for it in range(STEPS):
        lr, mom = onecycle(it, STEPS)  # lr_scheduler.step(accumulated_iter) before the forward
        for group in opt.param_groups:
            group['lr'], group['betas'] = lr, (mom, 0.99)
        opt.zero_grad()
        total, c, l, d = rpn_loss(net(x), labels, reg, anchor_rot)
        total.backward()
        gn = nn.utils.clip_grad_norm_(params, OPT['GRAD_NORM_CLIP'])
        with torch.no_grad():  # OptimWrapper.step: true weight decay on every parameter, then Adam
            for p in params:
                p.mul_(1 - OPT['WEIGHT_DECAY'] * lr)
        opt.step()
        rows.append([total.item(), c.item(), l.item(), d.item(), lr, mom, float(gn)])
    return rows


# ---------------- the lsf3d checkpoint container (docs/checkpoint.md, version 1) ----------------
DTYPES = {np.dtype('float32'): 0, np.dtype('float64'): 1, np.dtype('int32'): 2, np.dtype('int64'): 3,
          np.dtype('uint8'): 4}


def write_container(path, tensors, texts):
    records = []
    for name, a in tensors:
        a = np.array(a, order='C')  # (np.ascontiguousarray would turn a 0-d scalar into shape (1,))
        payload = a.astype(a.dtype.newbyteorder('<')).tobytes()
        nb = name.encode()
        head = struct.pack('<BBHIQ', 1, DTYPES[a.dtype], a.ndim, len(nb), len(payload))
        head += b''.join(struct.pack('<q', d) for d in a.shape) + nb
        records.append(head + payload + struct.pack('<I', zlib.crc32(head + payload)))
    for name, text in texts:
        nb, payload = name.encode(), text.encode()
        head = struct.pack('<BBHIQ', 2, 0, 0, len(nb), len(payload)) + nb
        records.append(head + payload + struct.pack('<I', zlib.crc32(head + payload)))
    total = 32 + sum(len(r) for r in records)
    header = b'LSF3DCKP' + struct.pack('<IIQ', 1, len(records), total)
    header += struct.pack('<II', zlib.crc32(header), 0)
    tmp = '%s.tmp.%d' % (path, os.getpid())
    with open(tmp, 'wb') as f:
        f.write(header + b''.join(records))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def f32(t):
    return t.detach().to(torch.float32).numpy()


def run_mode(net, init, x, probes, train, out):
    """One forward + probe-loss backward from the initial state in train or eval mode."""
    net.load_state_dict(init)
    net.train(train)
    net.zero_grad()
    xi = x.clone().requires_grad_(True)
    o = net(xi)
    loss = sum((o[k] * probes[k]).sum() for k in probes)
    loss.backward()
    mode = 'train' if train else 'eval'
    out.append((mode + '/probe_loss', np.array(loss.item(), dtype=np.float64)))
    for k, v in o.items():
        out.append(('%s/out/%s' % (mode, k), f32(v)))
    out.append((mode + '/grad/spatial_features', f32(xi.grad)))
    for name, p in net.named_parameters():
        out.append(('%s/grad/%s' % (mode, name), f32(p.grad)))
    if train:  # BN running statistics after the one training forward
        for name, t in net.state_dict().items():
            if 'running' in name or 'num_batches' in name:
                out.append(('train/state/' + name, t.clone().numpy() if t.dtype == torch.int64 else f32(t)))


def main():
    out_path = sys.argv[1] if len(sys.argv) > 1 else os.path.normpath(os.path.join(
        os.path.dirname(os.path.abspath(__file__)), '..', 'data', 'golden', 'bev_head.lsfckp'))
    torch.manual_seed(SEED)
    torch.use_deterministic_algorithms(True)
    g = torch.Generator().manual_seed(SEED)
    net = Net().double()
    init = seeded_state(net, g)
    x = torch.randn(B, C_IN, H, W, generator=g, dtype=torch.float64).float().double()
    with torch.no_grad():
        shapes = {k: v.shape for k, v in net(x).items()}
    probes = {k: torch.randn(shapes[k], generator=g, dtype=torch.float64).float().double()
              for k in ['spatial_features_2d', 'cls_preds', 'box_preds', 'dir_cls_preds']}
    n_anchors = H * W * len(ROTATIONS)  # memory order (y, x, rotation)
    anchor_rot = torch.tensor([ROTATIONS[i % len(ROTATIONS)] for i in range(n_anchors)], dtype=torch.float64)
    labels, reg = fixed_targets(g, n_anchors)

    t = [('cfg/input_shape', np.array([B, C_IN, H, W], dtype=np.int64))]
    t += [('cfg/' + k, np.array(v, dtype=np.int64)) for k, v in BEV.items()]
    t += [('cfg/opt', np.array([OPT['LR'], OPT['WEIGHT_DECAY'], *OPT['MOMS'], OPT['DIV_FACTOR'], OPT['PCT_START'],
                                OPT['GRAD_NORM_CLIP'], STEPS], dtype=np.float64))]
    t += [('cfg/anchor_rotations', np.array(ROTATIONS, dtype=np.float64)), ('input/spatial_features', f32(x))]
    t += [('init/' + k, v.clone().numpy() if v.dtype == torch.int64 else f32(v)) for k, v in init.items()]
    t += [('probe/' + k, f32(v)) for k, v in probes.items()]
    run_mode(net, init, x, probes, True, t)
    run_mode(net, init, x, probes, False, t)
    net.load_state_dict(init)
    net.train()
    rows = trajectory(net, x, labels, reg, anchor_rot)
    t += [('targets/labels', labels.to(torch.int32).numpy()), ('targets/reg_targets', f32(reg)),
          ('trajectory/loss', np.array(rows, dtype=np.float64))]
    t += [('trajectory/final/' + k, f32(v)) for k, v in net.state_dict().items() if v.dtype != torch.int64]
    npos, nign = record_assignment(g, t)
    record_second_head(g, t)
    per_class = record_assignment_multiclass(g, t)
    info = ('lsf3d golden: BaseBEVBackbone + AnchorHeadSingle (OpenPCDet), float64 reference\n'
            'recorded by tools/record_golden.py, torch %s, numpy %s, seed %d\n'
            'trajectory/loss columns: total, cls, loc, dir, lr, mom, grad_norm_before_clip\n'
            'cfg/opt: LR, WEIGHT_DECAY, MOMS[0], MOMS[1], DIV_FACTOR, PCT_START, GRAD_NORM_CLIP, steps\n'
            % (torch.__version__, np.__version__, SEED))
    write_container(out_path, t, [('info', info)])
    for i, r in enumerate(rows):
        print('step %d  loss %.6f  (cls %.6f loc %.6f dir %.6f)  lr %.5f mom %.4f |g| %.4f' % (i, *r))
    print('assignment: positives per frame %s, ignored %s' % (npos, nign))
    print('3-class assignment: positives (Car, Ped, Cyc) per frame %s' % per_class)
    print('wrote %s (%d bytes, %d tensors)' % (out_path, os.path.getsize(out_path), len(t)))


if __name__ == '__main__':
    main()
