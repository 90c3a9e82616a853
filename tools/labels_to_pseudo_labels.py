#!/usr/bin/python3
"""Write a KITTI-format dataset's training labels as an ST3D pseudo-label file (docs/self_training.md).

A diagnostic: `lsf train` with SELF_TRAIN.INIT_PS pointing at this file (and no pseudo-label
rounds: UPDATE_PSEUDO_LABEL=[] and UPDATE_PSEUDO_LABEL_INTERVAL=1000) trains on the target's true
boxes through the self-training pipeline, which separates the pipeline from the quality of the
model's pseudo-labels.

    tools/labels_to_pseudo_labels.py ROOT OUT.txt [--class Car] [--shift-z DZ]

ROOT holds ImageSets/train.txt and training/{label_2,calib}. Boxes go to the LiDAR frame
(calib: R0_rect, Tr_velo_to_cam; the centre half a height above the label's bottom centre, heading
-(rotation_y + pi/2)), then DATA_CONFIG_TAR.SHIFT_COOR's z is added (--shift-z, metres). Each box is
a positive of score 1.
"""
import argparse
import os
import sys

import numpy as np


def read_calib(path):
    cal = {}
    for line in open(path):
        if ':' in line:
            k, v = line.split(':', 1)
            cal[k.strip()] = np.array([float(x) for x in v.split()])
    for key in ('R0_rect', 'Tr_velo_to_cam'):
        if key not in cal:
            sys.exit('%s: no %s line' % (path, key))
    tr = np.vstack([cal['Tr_velo_to_cam'].reshape(3, 4), [0, 0, 0, 1]])
    r0 = np.eye(4)
    r0[:3, :3] = cal['R0_rect'].reshape(3, 3)
    return np.linalg.inv(r0 @ tr)  # rectified camera -> LiDAR


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('root')
    ap.add_argument('out')
    ap.add_argument('--class', dest='cls', default='Car')
    ap.add_argument('--shift-z', type=float, default=0.0)
    a = ap.parse_args()
    ids = [l.strip() for l in open(os.path.join(a.root, 'ImageSets', 'train.txt')) if l.strip()]
    lines = ['lsf-st3d-pseudo-labels 1',
             "# per frame: 'frame ID N', then N lines 'x y z dx dy dz heading label score counter' "
             "(label -k = ignored box of class k)",
             'epoch 0', 'frames %d' % len(ids)]
    for i in ids:
        to_lidar = read_calib(os.path.join(a.root, 'training', 'calib', i + '.txt'))
        boxes = []
        label = os.path.join(a.root, 'training', 'label_2', i + '.txt')
        for n, line in enumerate(open(label), 1):
            t = line.split()
            if not t or t[0] != a.cls:
                continue
            if len(t) < 15:
                sys.exit('%s:%d: %d fields, a KITTI label has 15' % (label, n, len(t)))
            h, w, l, x, y, z, ry = map(float, t[8:15])
            p = to_lidar @ np.array([x, y, z, 1.0])
            boxes.append((p[0], p[1], p[2] + h / 2 + a.shift_z, l, w, h, -(ry + np.pi / 2)))
        lines.append('frame %s %d' % (i, len(boxes)))
        lines += ['%.9g %.9g %.9g %.9g %.9g %.9g %.9g 1 1 0' % b for b in boxes]
    tmp = a.out + '.tmp'
    with open(tmp, 'w') as f:
        f.write('\n'.join(lines) + '\n')
    os.replace(tmp, a.out)


if __name__ == '__main__':
    main()
