// to_kitti_objects: see kitti_results.h.
#include "detectors/datasets/kitti/kitti_results.h"

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"

namespace lsf::det {

std::vector<KittiObject> to_kitti_objects(const Detections& d, const std::vector<std::string>& class_names,
                                          const Calib& calib, int image_w, int image_h) {
    std::vector<KittiObject> out;
    for (size_t i = 0; i < d.boxes.size(); ++i) {
        const int label = d.labels[i];
        LSF_CHECK(label >= 1 && label <= int(class_names.size()), "detection label %d outside CLASS_NAMES", label);
        KittiObject o;
        o.type = class_names[size_t(label - 1)];
        o.truncated = -1;  // OpenPCDet writes '-1 -1' for truncation and occlusion
        o.occluded = -1;
        o.box = lidar_to_camera(d.boxes[i], calib);
        o.alpha = observation_alpha(d.boxes[i]);
        o.bbox = project_to_image_box(o.box, calib, image_w, image_h);
        o.score = d.scores[i];
        o.has_score = true;
        out.push_back(o);
    }
    return out;
}

}  // namespace lsf::det
