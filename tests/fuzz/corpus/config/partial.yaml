# A partial config: everything else takes OpenPCDet's defaults.
CLASS_NAMES: ['Car', 'Pedestrian']
DATA_CONFIG:
    POINT_CLOUD_RANGE: [0, -40, -3, 70.4, 40, 1]
    POINT_VALUE_LIMITS: {MAX_ABS_XYZ: 200.0, INTENSITY_RANGE: [0, 255], ON_VIOLATION: drop}
OPTIMIZATION:
    LR: 0.003
    NUM_EPOCHS: 2
