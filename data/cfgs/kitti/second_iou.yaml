# A short path to OpenPCDet's published SECOND-IoU (3 classes): the file itself is
# cfgs/kitti_models/second_iou.yaml, loaded unchanged; TAG = second_iou, EXP_GROUP_PATH = kitti.
_BASE_CONFIG_: cfgs/kitti_models/second_iou.yaml
