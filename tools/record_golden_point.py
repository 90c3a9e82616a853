#!/usr/bin/python3
# Records the golden reference of PV-RCNN's point ops (docs/point.md): OpenPCDet's pointnet2_stack
# (pcdet/ops/pointnet2/pointnet2_stack: farthest_point_sample's CUDA block, the stacked ball_query
# kernel, grouping_operation, QueryAndGroup, StackSAModuleMSG) and VoxelSetAbstraction's
# bilinear_interpolate_torch, rewritten for the CPU: the CUDA kernels as float32 numpy loops (thread by
# thread for FPS), the modules in plain torch (Conv2d 1x1 + BatchNorm2d + ReLU, max_pool2d) run in
# float64 on float32-rounded seeded weights. Writes data/golden/point_ops.lsfckp (lsf3d's checkpoint
# container) for tests/golden/test_golden_point.cpp. Usage: tools/record_golden_point.py [OUT]
import math
import os
import sys

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
# the same container as bev_head.lsfckp, and the same seeded weights (1x1 convs: fan-in = Cin)
from record_golden import seeded_state, write_container  # noqa: E402

SEED = 20261220
XYZ_CNT = [70, 45]          # points per frame
NPOINT = 50                 # keypoints per frame (frame 1 has fewer points: indices repeat)
RADII, NSAMPLES = [0.5, 1.0], [4, 8]
C_FEAT = 3
MLPS = [[C_FEAT + 3, 4, 5], [C_FEAT + 3, 6]]


# ---------------- the CUDA kernels as loops (float32) ----------------
def opt_n_threads(n):
    pow_2 = int(math.log(float(n)) / math.log(2.0))
    return max(min(1 << pow_2, 1024), 1)


def farthest_point_sample(p, m):
    """farthest_point_sampling_kernel for one frame (B = 1): strided scans per thread + tree reduction."""
    n, T = p.shape[0], opt_n_threads(p.shape[0])
    temp = np.full(n, 1e10, dtype=np.float32)
    out, old = [0], 0
    for _ in range(1, m):
        dists, di = np.zeros(T, np.float32), np.zeros(T, np.int64)
        for tid in range(T):
            besti, best = 0, np.float32(-1)
            for k in range(tid, n, T):
                dx, dy, dz = p[k, 0] - p[old, 0], p[k, 1] - p[old, 1], p[k, 2] - p[old, 2]
                d = np.float32(dx * dx + dy * dy + dz * dz)
                d2 = min(d, temp[k])
                temp[k] = d2
                if d2 > best:
                    besti, best = k, d2
            dists[tid], di[tid] = best, besti
        s = T // 2
        while s >= 1:
            for tid in range(s):
                v1, v2 = dists[tid], dists[tid + s]
                dists[tid], di[tid] = max(v1, v2), (di[tid + s] if v2 > v1 else di[tid])
            s //= 2
        old = int(di[0])
        out.append(old)
    return out


def vsa_keypoints(p, m):
    """VoxelSetAbstraction.get_sampled_points (FPS): fewer points than keypoints -> repeat the first n."""
    idx = farthest_point_sample(p, m)
    if p.shape[0] < m:
        n = p.shape[0]
        idx = (idx[:n] * (m // n + 1))[:m]
    return idx


def ball_query(radius, nsample, xyz, xyz_cnt, new_xyz, new_cnt):
    """ball_query_kernel_stack, then BallQuery.forward's empty-ball handling."""
    r2 = np.float32(radius) * np.float32(radius)
    idx = np.zeros((new_xyz.shape[0], nsample), np.int32)
    xs, ns = np.cumsum([0] + xyz_cnt), np.cumsum([0] + new_cnt)
    for b in range(len(xyz_cnt)):
        pts = xyz[xs[b]:xs[b + 1]]
        for m in range(ns[b], ns[b + 1]):
            c, cnt = new_xyz[m], 0
            for k in range(pts.shape[0]):
                d = pts[k]
                d2 = np.float32((c[0] - d[0]) * (c[0] - d[0]) + (c[1] - d[1]) * (c[1] - d[1]) + (c[2] - d[2]) * (c[2] - d[2]))
                if d2 < r2:
                    if cnt == 0:
                        idx[m, :] = k
                    idx[m, cnt] = k
                    cnt += 1
                    if cnt >= nsample:
                        break
            if cnt == 0:
                idx[m, 0] = -1
    empty = idx[:, 0] == -1
    idx[empty] = 0
    return idx, empty


def grouping_operation(features, features_cnt, idx, idx_cnt):
    """group_points_kernel_stack: (M, C, nsample) with frame-local idx shifted to the frame's rows."""
    starts, out = np.cumsum([0] + features_cnt), []
    frame = np.repeat(np.arange(len(idx_cnt)), idx_cnt)
    g = torch.as_tensor(idx.astype(np.int64) + starts[frame][:, None])
    return features[g].permute(0, 2, 1)  # (M, nsample, C) -> (M, C, nsample)


class QueryAndGroup(nn.Module):
    def __init__(self, radius, nsample):
        super().__init__()
        self.radius, self.nsample = radius, nsample

    def forward(self, xyz, xyz_cnt, new_xyz, new_cnt, features):
        idx, empty = ball_query(self.radius, self.nsample, xyz.float().numpy(), xyz_cnt, new_xyz.float().numpy(), new_cnt)
        grouped_xyz = grouping_operation(xyz, xyz_cnt, idx, new_cnt)            # float32, as upstream
        grouped_xyz = (grouped_xyz - new_xyz.unsqueeze(-1)).to(features.dtype)
        grouped_xyz[torch.as_tensor(empty)] = 0
        grouped_features = grouping_operation(features, xyz_cnt, idx, new_cnt)
        grouped_features[torch.as_tensor(empty)] = 0
        return torch.cat([grouped_xyz, grouped_features], dim=1), idx, empty


class StackSAModuleMSG(nn.Module):
    def __init__(self, radii, nsamples, mlps):
        super().__init__()
        self.groupers, self.mlps = nn.ModuleList(), nn.ModuleList()
        for i in range(len(radii)):
            self.groupers.append(QueryAndGroup(radii[i], nsamples[i]))
            spec, layers = mlps[i], []
            for k in range(len(spec) - 1):
                layers += [nn.Conv2d(spec[k], spec[k + 1], kernel_size=1, bias=False), nn.BatchNorm2d(spec[k + 1]),
                           nn.ReLU()]
            self.mlps.append(nn.Sequential(*layers))

    def forward(self, xyz, xyz_cnt, new_xyz, new_cnt, features):
        outs, balls = [], []
        for k in range(len(self.groupers)):
            f, idx, empty = self.groupers[k](xyz, xyz_cnt, new_xyz, new_cnt, features)
            f = f.permute(1, 0, 2).unsqueeze(dim=0)
            f = self.mlps[k](f)
            f = F.max_pool2d(f, kernel_size=[1, f.size(3)]).squeeze(dim=-1)
            outs.append(f.squeeze(dim=0).permute(1, 0))
            balls.append((idx, empty))
        return torch.cat(outs, dim=1), balls


def bilinear_interpolate_torch(im, x, y):
    """VoxelSetAbstraction's, verbatim: im (H, W, C)."""
    x0 = torch.floor(x).long()
    x1 = x0 + 1
    y0 = torch.floor(y).long()
    y1 = y0 + 1
    x0 = torch.clamp(x0, 0, im.shape[1] - 1)
    x1 = torch.clamp(x1, 0, im.shape[1] - 1)
    y0 = torch.clamp(y0, 0, im.shape[0] - 1)
    y1 = torch.clamp(y1, 0, im.shape[0] - 1)
    Ia, Ib, Ic, Id = im[y0, x0], im[y1, x0], im[y0, x1], im[y1, x1]
    wa = (x1.type_as(x) - x) * (y1.type_as(y) - y)
    wb = (x1.type_as(x) - x) * (y - y0.type_as(y))
    wc = (x - x0.type_as(x)) * (y1.type_as(y) - y)
    wd = (x - x0.type_as(x)) * (y - y0.type_as(y))
    return torch.t((torch.t(Ia) * wa)) + torch.t(torch.t(Ib) * wb) + torch.t(torch.t(Ic) * wc) + torch.t(torch.t(Id) * wd)


# ---------------- the case ----------------
def make_points(g):
    frames = []
    for n in XYZ_CNT:
        centre = torch.randn(3, generator=g, dtype=torch.float64)
        p = centre + 0.7 * torch.randn(n, 3, generator=g, dtype=torch.float64)
        p[: n // 5] = torch.round(p[: n // 5] * 2) / 2  # lattice points: exact distances and FPS ties
        frames.append(p.float())
    return torch.cat(frames, 0)


def main():
    out_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), '..', 'data', 'golden',
                                                                   'point_ops.lsfckp')
    g = torch.Generator().manual_seed(SEED)
    xyz = make_points(g)
    feats = torch.randn(xyz.shape[0], C_FEAT, generator=g, dtype=torch.float64).float().double()
    t = [('xyz', xyz.numpy()), ('xyz_cnt', np.array(XYZ_CNT, np.int64)), ('features', feats.numpy())]
    starts = np.cumsum([0] + XYZ_CNT)
    kp_idx = []
    for b, n in enumerate(XYZ_CNT):
        kp_idx += [starts[b] + i for i in vsa_keypoints(xyz[starts[b]:starts[b + 1]].numpy(), NPOINT)]
    kp_idx = np.array(kp_idx, np.int64)
    t.append(('fps/idx', kp_idx))
    new_xyz, new_cnt = xyz[torch.as_tensor(kp_idx)], [NPOINT] * len(XYZ_CNT)
    new_xyz[NPOINT - 1] = torch.tensor([30.0, 30.0, 30.0])  # one far centre: an empty ball at every radius
    t.append(('new_xyz', new_xyz.numpy()))

    sa = StackSAModuleMSG(RADII, NSAMPLES, [list(m) for m in MLPS]).double()
    sa.load_state_dict(seeded_state(sa, g))
    for name, v in sa.state_dict().items():
        if not name.endswith('num_batches_tracked'):
            t.append(('sa/init/' + name, v.clone().numpy()))  # a copy: training updates the buffers in place
    sa.eval()
    with torch.no_grad():
        out_eval, balls = sa(xyz, XYZ_CNT, new_xyz, new_cnt, feats)
    t.append(('sa/eval/out', out_eval.numpy()))
    for k, (idx, empty) in enumerate(balls):
        t += [('ball/%d/idx' % k, idx), ('ball/%d/empty' % k, empty.astype(np.uint8))]
    sa.train()
    f = feats.clone().requires_grad_(True)
    out_train, _ = sa(xyz, XYZ_CNT, new_xyz, new_cnt, f)
    probe = torch.randn(out_train.shape, generator=g, dtype=torch.float64)
    (out_train * probe).sum().backward()
    t += [('sa/train/out', out_train.detach().numpy()), ('sa/train/probe', probe.numpy()),
          ('sa/train/grad/features', f.grad.numpy())]
    for name, p in sa.named_parameters():
        t.append(('sa/train/grad/' + name, p.grad.numpy()))
    for name, v in sa.state_dict().items():
        if 'running' in name:
            t.append(('sa/train/after/' + name, v.clone().numpy()))

    # BEV sampling: (B, C, H, W) = (2, 3, 5, 6), keypoints inside, on pixels and past every border.
    bev = torch.randn(2, 3, 5, 6, generator=g, dtype=torch.float64).float().double().requires_grad_(True)
    xy = (torch.rand(14, 2, generator=g, dtype=torch.float64) * torch.tensor([7.0, 6.0]) - 0.5).float().double()
    xy[0], xy[1], xy[2], xy[3] = torch.tensor([0.0, 0.0]), torch.tensor([5.0, 2.0]), torch.tensor([2.0, 4.0]), \
        torch.tensor([-1.5, 6.5])
    bev_cnt = [8, 6]
    outs = []
    for k in range(2):
        sl = slice(sum(bev_cnt[:k]), sum(bev_cnt[:k + 1]))
        outs.append(bilinear_interpolate_torch(bev[k].permute(1, 2, 0), xy[sl, 0], xy[sl, 1]))
    bev_out = torch.cat(outs, 0)
    bev_probe = torch.randn(bev_out.shape, generator=g, dtype=torch.float64)
    (bev_out * bev_probe).sum().backward()
    t += [('bev/map', bev.detach().numpy()), ('bev/xy', xy.numpy()), ('bev/cnt', np.array(bev_cnt, np.int64)),
          ('bev/out', bev_out.detach().numpy()), ('bev/probe', bev_probe.numpy()), ('bev/grad', bev.grad.numpy())]
    text = [('about', 'tools/record_golden_point.py seed %d, torch %s' % (SEED, torch.__version__))]
    write_container(out_path, t, text)
    print('wrote %s (%d bytes, %d tensors)' % (out_path, os.path.getsize(out_path), len(t)))


if __name__ == '__main__':
    main()
