# A short path to OpenPCDet's published SECOND (3 classes): the file itself is
# cfgs/kitti_models/second.yaml, loaded unchanged; TAG = second, EXP_GROUP_PATH = kitti.
_BASE_CONFIG_: cfgs/kitti_models/second.yaml
