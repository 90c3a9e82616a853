// SHIFT_COOR and the FOV box filter: see cross_domain.h.
#include "detectors/datasets/kitti/cross_domain.h"

#include <algorithm>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"

namespace lsf::det {

void shift_points_and_boxes(const std::vector<double>& shift, PointCloud* points, std::vector<Box3D>* boxes) {
    if (shift.empty()) return;
    LSF_CHECK(shift.size() == 3, "SHIFT_COOR needs 3 values, got %zu", shift.size());
    LSF_CHECK(points->dim >= 3, "SHIFT_COOR: points with %d features", points->dim);
    for (int64_t i = 0; i < points->size(); ++i) {
        float* p = points->point(i);
        for (int k = 0; k < 3; ++k) p[k] = float(double(p[k]) + shift[size_t(k)]);
    }
    for (Box3D& b : *boxes) {
        b.x += shift[0];
        b.y += shift[1];
        b.z += shift[2];
    }
}

void unshift_detections(const std::vector<double>& shift, Detections* d) {
    if (shift.empty()) return;
    LSF_CHECK(shift.size() == 3, "SHIFT_COOR needs 3 values, got %zu", shift.size());
    for (Box3D& b : d->boxes) {
        b.x -= shift[0];
        b.y -= shift[1];
        b.z -= shift[2];
    }
}

void fov_filter_detections(Detections* d, const Calib& calib, int image_w, int image_h, double margin) {
    LSF_CHECK(image_w > 0 && image_h > 0, "FOV_FILTER: image size %d x %d", image_w, image_h);
    Detections out;
    for (size_t i = 0; i < d->boxes.size(); ++i) {
        const Box3D& b = d->boxes[i];
        const Vec3 uvd = rect_to_image(lidar_to_rect({b.x, b.y, b.z}, calib), calib);
        const bool in = uvd[2] >= 0 && uvd[0] >= -margin && uvd[0] < image_w + margin && uvd[1] >= -margin &&
                        uvd[1] < image_h + margin;
        if (!in) continue;
        out.boxes.push_back(b);
        out.scores.push_back(d->scores[i]);
        out.labels.push_back(d->labels[i]);
    }
    *d = std::move(out);
}

void to_dataset_frame(const DataConfig& dc, const Calib& calib, int image_w, int image_h, Detections* det) {
    unshift_detections(dc.shift_coor, det);
    if (dc.test.box_filter.fov_filter) fov_filter_detections(det, calib, image_w, image_h);
}

std::vector<KittiObject> objects_in_range(std::vector<KittiObject> objs, const Calib& calib, const DataConfig& d) {
    const std::vector<double>& r = d.point_cloud_range;
    LSF_CHECK(r.size() == 6, "objects_in_range: POINT_CLOUD_RANGE has %zu values, not 6", r.size());
    const double sx = d.shift_coor.empty() ? 0 : d.shift_coor.at(0), sy = d.shift_coor.empty() ? 0 : d.shift_coor.at(1);
    auto outside = [&](const KittiObject& o) {
        if (o.type == "DontCare") return false;
        const Box3D b = camera_to_lidar(o.box, calib);
        const double x = b.x + sx, y = b.y + sy;
        return x < r[0] || x >= r[3] || y < r[1] || y >= r[4];
    };
    objs.erase(std::remove_if(objs.begin(), objs.end(), outside), objs.end());
    return objs;
}

}  // namespace lsf::det
