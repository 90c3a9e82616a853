#!/usr/bin/env python3
"""PyTorch peer for `lsf bench detector` (docs/performance.md): OpenPCDet's BaseBEVBackbone
(pcdet/models/backbones_2d/base_bev_backbone.py: ZeroPad + Conv3x3 stride s + BN + ReLU, then
LAYER_NUMS x [Conv3x3 + BN + ReLU] per block, ConvTranspose2d(k = s = UPSAMPLE_STRIDE) + BN + ReLU
de-blocks, concatenated) + AnchorHeadSingle's 1x1 convs (cls, box, dir: --head-out channels in
total) on a random (1, C, H, W) BEV map, timing forward (eval, no_grad) and forward + backward
(train mode, sum of outputs as the loss). Writes "forward_ms train_ms fwd_min fwd_max train_min
train_max": medians first, then ranges over --reps, never the best run alone.

Tuning (docs/performance.md "A fair PyTorch baseline"): torch.set_num_threads = OMP_NUM_THREADS
(the bench passes its own thread count), channels_last tensors and weights, and for inference the
TorchScript-frozen module (BatchNorm folded into the convs) through optimize_for_inference
(oneDNN-prepacked convolutions), timed A B A B against the eager module; the faster median is the
peer's forward.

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

    model = nn.Sequential(bev, head)
    x = x.contiguous(memory_format=torch.channels_last)  # NHWC: oneDNN's native layout, as ours

    # Inference, tuned as a performance engineer would: eval, channels_last, then TorchScript
    # frozen (BatchNorm folded into the convolutions) and optimize_for_inference (oneDNN-prepacked
    # convs). Both variants are timed A B A B; the peer's figure is the faster median of the two.
    model.eval()
    model = model.to(memory_format=torch.channels_last)
    with torch.no_grad():
        frozen = torch.jit.optimize_for_inference(torch.jit.freeze(torch.jit.script(model)))
        eager_t, frozen_t = [], []
        for r in range(2):  # warm-ups: JIT profiling runs, oneDNN primitive creation
            model(x), frozen(x)
        for r in range(a.reps):
            t0 = time.perf_counter()
            model(x)
            t1 = time.perf_counter()
            frozen(x)
            t2 = time.perf_counter()
            eager_t.append(t1 - t0)
            frozen_t.append(t2 - t1)
    fwd = frozen_t if median(frozen_t) <= median(eager_t) else eager_t
    fwd_name = "frozen" if fwd is frozen_t else "eager"
    # Training: BatchNorm in train mode cannot be folded; eager, channels_last.
    model.train()
    train = []
    for r in range(a.reps + 2):
        model.zero_grad()
        t0 = time.perf_counter()
        model(x).sum().backward()
        if r >= 2:
            train.append(time.perf_counter() - t0)
    print("torch %s, %d threads (%s): forward eager %s, frozen+optimize_for_inference %s, forward+backward %s ms "
          "(median [min, max] of %d)" % (torch.__version__, torch.get_num_threads(),
                                         "mkldnn" if torch.backends.mkldnn.is_available() else "no mkldnn", fmt(eager_t),
                                         fmt(frozen_t), fmt(train), a.reps))
    # "forward_median train_median forward_min forward_max train_min train_max" (ms); the peer's
    # forward is the faster variant by median.
    line = " ".join("%.3f" % (1e3 * v) for v in (median(fwd), median(train), min(fwd), max(fwd), min(train),
                                                   max(train)))
    print("peer forward: %s" % fwd_name)
    if a.out:
        with open(a.out, "w") as f:
            f.write(line + "\n")


def median(v):
    s = sorted(v)
    return s[len(s) // 2]  # upper median, as lsf::bench::median_of


def fmt(v):
    return "%.1f [%.1f, %.1f]" % (1e3 * median(v), 1e3 * min(v), 1e3 * max(v))


if __name__ == "__main__":
    main()
