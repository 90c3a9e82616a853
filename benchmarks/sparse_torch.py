#!/usr/bin/env python3
"""PyTorch peer for `lsf bench sparse` (docs/performance.md): runs the same sparse conv layers as
index_select -> mm -> index_add_ per kernel offset (spconv's CPU "Native" path) on the kernel maps,
inputs and weights exported by the C++ bench, times forward (no_grad) and backward (autograd, dX and
dW; the median of --reps is written, the range printed), and writes its outputs back so the bench can check max |diff| in the same run.
Run it with the tuned environment the bench sets: OMP_NUM_THREADS=2, OPENBLAS_NUM_THREADS=1,
OPENBLAS_CORETYPE=SkylakeX, GLIBC_TUNABLES malloc thresholds (docs/performance.md, "tuned" row).

usage: sparse_torch.py --in layers.bin --out results.bin --times times.txt [--reps 10]
"""
import argparse
import os
import struct
import time

import numpy as np
import torch


def read_layers(path):
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"LSFSPB1\0", "not an LSFSPB1 exchange file: " + path
    off = 8
    (n_layers,) = struct.unpack_from("<q", data, off)
    off += 8
    layers = []
    for _ in range(n_layers):
        name = data[off:off + 32].split(b"\0")[0].decode()
        off += 32
        K, n_in, n_out, cin, cout, ident = struct.unpack_from("<6q", data, off)
        off += 48

        def take(dtype, count):
            nonlocal off
            a = np.frombuffer(data, dtype=dtype, count=count, offset=off)
            off += a.nbytes
            return a

        start = take(np.int64, K + 1)
        pairs = int(start[-1])
        i_in = take(np.int32, pairs)
        i_out = take(np.int32, pairs)
        x = take(np.float32, n_in * cin).reshape(n_in, cin)
        w = take(np.float32, K * cin * cout).reshape(K, cin, cout)
        gy = take(np.float32, n_out * cout).reshape(n_out, cout)
        offsets = []
        for k in range(K):
            a, b = int(start[k]), int(start[k + 1])
            if b > a:
                offsets.append((k, torch.from_numpy(i_in[a:b].astype(np.int64)),
                                torch.from_numpy(i_out[a:b].astype(np.int64))))
        layers.append(dict(name=name, K=K, n_in=n_in, n_out=n_out, cin=cin, cout=cout, ident=ident,
                           offsets=offsets, x=torch.from_numpy(x.copy()), w=torch.from_numpy(w.copy()),
                           gy=torch.from_numpy(gy.copy())))
    return layers


def sparse_conv(x, w, layer):
    """y[out] += x[in] @ w[k] per offset; the SubM centre offset is one dense mm."""
    if layer["ident"] >= 0:
        y = x.mm(w[layer["ident"]])
    else:
        y = x.new_zeros(layer["n_out"], layer["cout"])
    for k, i_in, i_out in layer["offsets"]:
        y.index_add_(0, i_out, x.index_select(0, i_in).mm(w[k]))
    return y


def time_layer(layer, reps):
    fwd, bwd = [], []
    for it in range(reps + 2):
        with torch.no_grad():
            t0 = time.perf_counter()
            y = sparse_conv(layer["x"], layer["w"], layer)
            t1 = time.perf_counter()
        x = layer["x"].clone().requires_grad_(True)
        w = layer["w"].clone().requires_grad_(True)
        yg = sparse_conv(x, w, layer)
        t2 = time.perf_counter()
        yg.backward(layer["gy"])
        t3 = time.perf_counter()
        if it >= 2:
            fwd.append(t1 - t0)
            bwd.append(t3 - t2)
    print("%-10s fwd %s  bwd %s ms (median [min, max] of %d)" % (layer["name"], fmt(fwd), fmt(bwd), reps))
    return median(fwd), median(bwd), y, x.grad, w.grad


def median(v):
    s = sorted(v)
    return s[len(s) // 2]  # upper median, as lsf::bench::median_of


def fmt(v):
    return "%.3f [%.3f, %.3f]" % (1e3 * median(v), 1e3 * min(v), 1e3 * max(v))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--in", dest="inp", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--times", required=True)
    ap.add_argument("--reps", type=int, default=10)
    a = ap.parse_args()
    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "2")))
    layers = read_layers(a.inp)
    lines, blobs = [], []
    for layer in layers:
        tf, tb, y, dx, dw = time_layer(layer, a.reps)
        lines.append("%.9f %.9f" % (tf, tb))
        blobs += [y.numpy().astype(np.float32).tobytes(), dx.numpy().astype(np.float32).tobytes(),
                  dw.numpy().astype(np.float32).tobytes()]
    for path, payload in ((a.out, b"".join(blobs)), (a.times, ("\n".join(lines) + "\n").encode())):
        tmp = "%s.tmp.%d" % (path, os.getpid())
        with open(tmp, "wb") as f:
            f.write(payload)
        os.replace(tmp, path)
    print("torch %s, %d threads, %s" % (torch.__version__, torch.get_num_threads(),
                                        torch.__config__.parallel_info().splitlines()[0]))


if __name__ == "__main__":
    main()
