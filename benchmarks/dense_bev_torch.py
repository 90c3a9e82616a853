#!/usr/bin/env python3
"""PyTorch peer for `lsf bench detector` (docs/performance.md): OpenPCDet's BaseBEVBackbone
(pcdet/models/backbones_2d/base_bev_backbone.py: ZeroPad + Conv3x3 stride s + BN + ReLU, then
LAYER_NUMS x [Conv3x3 + BN + ReLU] per block, ConvTranspose2d(k = s = UPSAMPLE_STRIDE) + BN + ReLU
de-blocks, concatenated) + AnchorHeadSingle's 1x1 convs (cls, box, dir: --head-out channels in
total) on a random (1, C, H, W) BEV map, timing forward (eval, no_grad) and forward + backward
(train mode, sum of outputs as the loss). Writes "forward_ms train_ms" (minimum over --reps).

Run it with Debian's python3-torch (/usr/bin/python3) in the tuned environment the bench sets:
OMP_NUM_THREADS=2 OMP_PROC_BIND=close OMP_PLACES=cores OPENBLAS_NUM_THREADS=1
OPENBLAS_CORETYPE=SkylakeX GLIBC_TUNABLES=glibc.malloc.mmap_threshold=...:trim_threshold=...

usage: dense_bev_torch.py --in-channels 256 --height 200 --width 176 --layer-nums 5,5
       --layer-strides 1,2 --num-filters 128,256 --upsample-strides 1,2 --num-upsample-filters 256,256
       --head-out 20 [--reps 3] [--out times.txt]
"""
import argparse
import os
import time

import torch
from torch import nn


def ints(s):
    return [int(x) for x in s.split(",") if x]


class BaseBEVBackbone(nn.Module):
    def __init__(self, cin, layer_nums, layer_strides, num_filters, up_strides, up_filters):
        super().__init__()
        self.blocks, self.deblocks = nn.ModuleList(), nn.ModuleList()
        c_in = [cin] + num_filters[:-1]
        for i, n in enumerate(layer_nums):
            layers = [nn.ZeroPad2d(1), nn.Conv2d(c_in[i], num_filters[i], 3, layer_strides[i], 0, bias=False),
                      nn.BatchNorm2d(num_filters[i], eps=1e-3, momentum=0.01), nn.ReLU()]
            for _ in range(n):
                layers += [nn.Conv2d(num_filters[i], num_filters[i], 3, padding=1, bias=False),
                           nn.BatchNorm2d(num_filters[i], eps=1e-3, momentum=0.01), nn.ReLU()]
            self.blocks.append(nn.Sequential(*layers))
            s = up_strides[i]
            self.deblocks.append(nn.Sequential(
                nn.ConvTranspose2d(num_filters[i], up_filters[i], s, stride=s, bias=False),
                nn.BatchNorm2d(up_filters[i], eps=1e-3, momentum=0.01), nn.ReLU()))

    def forward(self, x):
        ups = []
        for b, d in zip(self.blocks, self.deblocks):
            x = b(x)
            ups.append(d(x))
        return torch.cat(ups, dim=1) if len(ups) > 1 else ups[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--in-channels", type=int, required=True)
    ap.add_argument("--height", type=int, required=True)
    ap.add_argument("--width", type=int, required=True)
    for k in ("layer-nums", "layer-strides", "num-filters", "upsample-strides", "num-upsample-filters"):
        ap.add_argument("--" + k, type=ints, required=True)
    ap.add_argument("--head-out", type=int, required=True)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "2")))
    torch.manual_seed(0)
    bev = BaseBEVBackbone(a.in_channels, a.layer_nums, a.layer_strides, a.num_filters, a.upsample_strides,
                          a.num_upsample_filters)
    head = nn.Conv2d(sum(a.num_upsample_filters), a.head_out, 1)  # cls + box + dir 1x1 convs as one
    x = torch.randn(1, a.in_channels, a.height, a.width)

    bev.eval(), head.eval()
    fwd = []
    with torch.no_grad():
        for r in range(a.reps + 1):
            t0 = time.perf_counter()
            head(bev(x))
            if r > 0:
                fwd.append(time.perf_counter() - t0)
    bev.train(), head.train()
    train = []
    for r in range(a.reps + 1):
        bev.zero_grad(), head.zero_grad()
        t0 = time.perf_counter()
        head(bev(x)).sum().backward()
        if r > 0:
            train.append(time.perf_counter() - t0)
    line = "%.3f %.3f" % (1e3 * min(fwd), 1e3 * min(train))
    print("torch %s, %d threads: forward %s ms, forward+backward %s ms" % (torch.__version__, torch.get_num_threads(),
                                                                          *line.split()))
    if a.out:
        with open(a.out, "w") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
