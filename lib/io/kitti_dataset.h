// A KITTI-format dataset root opened as an index of frames, loaded lazily (OpenPCDet
// pcdet/datasets/kitti/kitti_dataset.py): the split file (ImageSets/<split>.txt; a split name
// without its file is an error listing the splits present, never "every frame"), class filtering, MIN_POINTS_OF_GT, the
// POINT_CLOUD_RANGE crop and the camera-FOV crop (FOV_POINTS_ONLY); points outside the plausible
// value limits (point_limits.h) are an error, clipped or dropped. Opening a 20k-frame root
// reads only the split file (or one directory listing); each frame is read by load(i).
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "lib/geometry/box.h"
#include "lib/io/kitti.h"
#include "lib/io/point_cloud.h"
#include "lib/io/point_limits.h"

namespace lsf {

// The split name that means every frame of the velodyne folder (unless ImageSets/all.txt exists:
// then that file).
constexpr const char* kAllFrames = "all";

struct KittiDatasetOptions {
    std::string split = "train";             // ImageSets/<split>.txt, which must exist; "" or kAllFrames:
                                             // every frame of the velodyne folder
    std::string subset = "training";         // training/ or testing/
    std::string velodyne_dir = "velodyne";   // or velodyne_reduced, modes/16, ...
    int num_point_features = 4;              // floats per point in the .bin
    bool load_ring = true;                   // read ring/NNNNNN.bin when it exists
    bool load_labels = true;                 // false for testing/
    std::vector<std::string> classes;        // kept label types; empty = all but DontCare
    int min_points_of_gt = 0;                // drop GT boxes with fewer LiDAR points (0 = keep all)
    bool crop_range = false;                 // keep points inside point_cloud_range (set it)
    std::array<double, 6> point_cloud_range{};  // x0 y0 z0 x1 y1 z1, e.g. a config's POINT_CLOUD_RANGE
    bool fov_points_only = false;            // keep points projecting into image_2 (needs the PNG)
    // Called on each file's points (ring file read) before any crop; may set pc.ring to beam labels
    // (0 = highest beam) and returns their beam count (KittiFrame::beams). Beam labelling needs the
    // raw scan (LSF candidate views).
    std::function<int(PointCloud&)> label_beams;
    PointLimits point_limits;                // plausible values, checked on the file's points before any crop
    OutOfLimits on_out_of_limits = OutOfLimits::Error;  // error (default), clip or drop
};

struct KittiFrame {
    std::string id;                       // "000123"
    PointCloud points;                    // after the crops
    std::vector<KittiObject> objects;     // kept labels (camera frame)
    std::vector<Box3D> boxes;             // the same, as LiDAR boxes (OpenPCDet convention)
    std::vector<int> num_points_in_box;   // points inside each box (after the crops)
    Calib calib;
    int image_width = 0, image_height = 0;  // from image_2/NNNNNN.png when read (FOV crop)
    int beams = 0;                        // beam count of points.ring from label_beams (0 = not labelled)
};

class KittiDataset {
public:
    KittiDataset(const std::string& root, KittiDatasetOptions opts = {});

    int64_t size() const { return int64_t(ids_.size()); }
    const std::string& id(int64_t i) const;
    const std::vector<std::string>& ids() const { return ids_; }
    const KittiDatasetOptions& options() const { return opts_; }

    KittiFrame load(int64_t i) const;  // reads and processes one frame

    // Paths of a frame's files (they may not exist).
    std::string velodyne_path(const std::string& id) const;
    std::string ring_path(const std::string& id) const;
    std::string label_path(const std::string& id) const;
    std::string calib_path(const std::string& id) const;
    std::string image_path(const std::string& id) const;

private:
    std::string root_, base_;
    KittiDatasetOptions opts_;
    std::vector<std::string> ids_;
};

// Width and height from a PNG's IHDR chunk (no libpng in lib/). Throws on a non-PNG.
std::array<int, 2> read_png_size(const std::string& path);

// The split names of a root: the stems of ROOT/ImageSets/*.txt, sorted (empty without the folder).
std::vector<std::string> list_splits(const std::string& root);
// "" when ROOT/ImageSets/<split>.txt exists or split is "" / kAllFrames, else the error text:
// the missing file, the splits present and how to ask for every frame.
std::string missing_split_error(const std::string& root, const std::string& split);

// The ids of <root>/<subset>/<velodyne_dir>/*.bin, sorted.
std::vector<std::string> list_frame_ids(const std::string& dir, const std::string& ext = ".bin");

}  // namespace lsf
