CLASS_NAMES: [Car]
DATA_CONFIG:
    DATASET: KittiDataset
    DATA_PATH: ../data/sim_kitti
    PROCESSED_DATA_TAG: ''
    POINT_CLOUD_RANGE: [0.0, -12.8, -3.0, 25.6, 12.8, 1.0]
    MIN_POINTS_OF_GT: 0
    DATA_SPLIT:
        train: train
        test: val
    INFO_PATH:
        train: [kitti_infos_train.pkl]
        test: [kitti_infos_val.pkl]
    SAMPLED_INTERVAL:
        train: 1
        test: 1
    INFO_WITH_FAKELIDAR: False
    GET_ITEM_LIST: [points]
    FOV_POINTS_ONLY: True
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: [placeholder]
        AUG_CONFIG_LIST:
            -   NAME: random_world_flip
                ALONG_AXIS_LIST: [x]
            -   NAME: random_world_rotation
                WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]
            -   NAME: random_world_scaling
                WORLD_SCALE_RANGE: [0.95, 1.05]
    POINT_FEATURE_ENCODING:
        encoding_type: absolute_coordinates_encoding
        used_feature_list: [x, y, z, intensity]
        src_feature_list: [x, y, z, intensity]
    DATA_PROCESSOR:
        -   NAME: mask_points_and_boxes_outside_range
            REMOVE_OUTSIDE_BOXES: True
        -   NAME: shuffle_points
            SHUFFLE_ENABLED:
                train: True
                test: False
        -   NAME: transform_points_to_voxels
            VOXEL_SIZE: [0.1, 0.1, 0.1]
            MAX_POINTS_PER_VOXEL: 5
            MAX_NUMBER_OF_VOXELS:
                train: 16000
                test: 20000
    POINT_VALUE_LIMITS:
        MAX_ABS_XYZ: 1e+03
        INTENSITY_RANGE: [0.0, 1e+06]
        ON_VIOLATION: error
MODEL:
    NAME: SECONDNetIoU
    VFE:
        NAME: MeanVFE
    BACKBONE_3D:
        NAME: VoxelBackBone8x
        NUM_FILTERS: [4, 8, 16, 16, 32]
    MAP_TO_BEV:
        NAME: HeightCompression
        NUM_BEV_FEATURES: 64
    BACKBONE_2D:
        NAME: BaseBEVBackbone
        LAYER_NUMS: [1, 1]
        LAYER_STRIDES: [1, 2]
        NUM_FILTERS: [32, 64]
        UPSAMPLE_STRIDES: [1, 2]
        NUM_UPSAMPLE_FILTERS: [64, 64]
    DENSE_HEAD:
        NAME: AnchorHeadSingle
        CLASS_AGNOSTIC: False
        USE_DIRECTION_CLASSIFIER: True
        DIR_OFFSET: 0.78539
        DIR_LIMIT_OFFSET: 0.0
        NUM_DIR_BINS: 2
        ANCHOR_GENERATOR_CONFIG:
            -   class_name: Car
                anchor_sizes: [[3.9, 1.6, 1.56]]
                anchor_rotations: [0.0, 1.57]
                anchor_bottom_heights: [-1.78]
                align_center: False
                feature_map_stride: 8
                matched_threshold: 0.6
                unmatched_threshold: 0.45
        TARGET_ASSIGNER_CONFIG:
            NAME: AxisAlignedTargetAssigner
            POS_FRACTION: -1.0
            SAMPLE_SIZE: 512
            NORM_BY_NUM_EXAMPLES: False
            MATCH_HEIGHT: False
            BOX_CODER: ResidualCoder
        LOSS_CONFIG:
            LOSS_WEIGHTS:
                cls_weight: 1.0
                loc_weight: 2.0
                dir_weight: 0.2
                code_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    ROI_HEAD:
        NAME: SECONDHead
        CLASS_AGNOSTIC: True
        SHARED_FC: [64, 64]
        IOU_FC: [64, 64]
        DP_RATIO: 0.3
        NMS_CONFIG:
            TRAIN:
                MULTI_CLASSES_NMS: False
                NMS_TYPE: nms_gpu
                NMS_THRESH: 0.8
                NMS_PRE_MAXSIZE: 2048
                NMS_POST_MAXSIZE: 256
            TEST:
                MULTI_CLASSES_NMS: False
                NMS_TYPE: nms_gpu
                NMS_THRESH: 0.7
                NMS_PRE_MAXSIZE: 512
                NMS_POST_MAXSIZE: 100
        ROI_GRID_POOL:
            GRID_SIZE: 7
            IN_CHANNEL: 128
            DOWNSAMPLE_RATIO: 8
        TARGET_CONFIG:
            BOX_CODER: ResidualCoder
            ROI_PER_IMAGE: 128
            FG_RATIO: 0.5
            SAMPLE_ROI_BY_EACH_CLASS: True
            CLS_SCORE_TYPE: roi_iou
            CLS_FG_THRESH: 0.75
            CLS_BG_THRESH: 0.25
            CLS_BG_THRESH_LO: 0.1
            HARD_BG_RATIO: 0.8
            REG_FG_THRESH: 0.55
        LOSS_CONFIG:
            IOU_LOSS: BinaryCrossEntropy
            LOSS_WEIGHTS:
                rcnn_iou_weight: 1.0
                code_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    POST_PROCESSING:
        RECALL_THRESH_LIST: [0.3, 0.5, 0.7]
        SCORE_THRESH: 0.1
        OUTPUT_RAW_SCORE: False
        EVAL_METRIC: kitti
        NMS_CONFIG:
            MULTI_CLASSES_NMS: False
            NMS_TYPE: nms_gpu
            NMS_THRESH: 0.01
            NMS_PRE_MAXSIZE: 4096
            NMS_POST_MAXSIZE: 500
OPTIMIZATION:
    BATCH_SIZE_PER_GPU: 1
    NUM_EPOCHS: 2
    OPTIMIZER: adam_onecycle
    LR: 0.003
    WEIGHT_DECAY: 0.01
    MOMENTUM: 0.9
    MOMS: [0.95, 0.85]
    PCT_START: 0.4
    DIV_FACTOR: 1e+01
    DECAY_STEP_LIST: [35.0, 45.0]
    LR_DECAY: 0.1
    LR_CLIP: 1e-07
    LR_WARMUP: False
    WARMUP_EPOCH: 1
    GRAD_NORM_CLIP: 1e+01
