// KITTI object-detection files (docs/io.md): velodyne .bin, the ring side file
// (training/ring/NNNNNN.bin, one uint8 beam index per point), label_2 / result lines, calib and
// ImageSets split files. Follows OpenPCDet pcdet/utils/object3d_kitti.py, calibration_kitti.py.
// Readers throw lsf::Error naming the file and line (text) or byte offset (binary); writers are
// atomic (temporary file + rename).
#pragma once
#include <array>
#include <string>
#include <vector>

#include "lib/geometry/box.h"
#include "lib/io/kitti_label.h"
#include "lib/io/point_cloud.h"

namespace lsf {

// ---- velodyne/NNNNNN.bin: N x 4 float32 (x, y, z, reflectance) ----
PointCloud read_kitti_velodyne(const std::string& path);
void write_kitti_velodyne(const std::string& path, const PointCloud& pc);  // pc.dim must be 4

// ---- ring/NNNNNN.bin: N uint8, 0 = highest beam. expected_points < 0: no count check ----
std::vector<uint8_t> read_kitti_ring(const std::string& path, int64_t expected_points = -1);
void write_kitti_ring(const std::string& path, const std::vector<uint8_t>& ring);

// ---- label_2 / results ----
// The known KITTI classes: Car Van Truck Pedestrian Person_sitting Cyclist Tram Misc DontCare.
bool is_kitti_class(const std::string& type);
// One line; fields = 15 (label) or 16 (result, with score). Throws naming `where` (e.g. "f.txt:3").
KittiObject parse_kitti_object(const std::string& line, bool with_score, const std::string& where);
// Label file: 15 fields per line; a 16th field (score) is accepted and stored. Blank lines skipped.
std::vector<KittiObject> read_kitti_label(const std::string& path);
// Result file: exactly 16 fields per line. An empty file = no detections.
std::vector<KittiObject> read_kitti_result(const std::string& path);
// precision < 0: shortest text that reads back to the same double (exact round trip);
// precision = 2 / 4 reproduces KITTI's labels / OpenPCDet's result files (%.2f / %.4f).
std::string format_kitti_object(const KittiObject& o, bool with_score, int precision = -1);
void write_kitti_label(const std::string& path, const std::vector<KittiObject>& objs, int precision = -1);
void write_kitti_result(const std::string& path, const std::vector<KittiObject>& objs, int precision = -1);

// ---- calib/NNNNNN.txt ----
// Every matrix of the file. Missing P0/P1/P3/Tr_imu_to_velo are allowed (has_* false);
// P2, R0_rect and Tr_velo_to_cam are required and must be invertible (their 3x3 parts): a
// singular one is an error naming the file and the matrix.
struct KittiCalibFile {
    std::array<double, 12> P0{}, P1{}, P2{}, P3{};
    std::array<double, 9> R0_rect{};
    std::array<double, 12> Tr_velo_to_cam{}, Tr_imu_to_velo{};
    bool has_P0 = false, has_P1 = false, has_P3 = false, has_Tr_imu_to_velo = false;
    Calib calib() const;  // P2, R0_rect, Tr_velo_to_cam
};
KittiCalibFile read_kitti_calib_file(const std::string& path);
Calib read_kitti_calib(const std::string& path);
// Writes all seven lines in KITTI's order; matrices absent from a plain Calib are written as
// P0 = P1 = P3 = P2 and Tr_imu_to_velo = [I | 0], so every KITTI tool can read the file.
void write_kitti_calib(const std::string& path, const KittiCalibFile& c);
void write_kitti_calib(const std::string& path, const Calib& c);

// ---- ImageSets/{train,val,test}.txt: one id per line ----
std::vector<std::string> read_image_set(const std::string& path);
void write_image_set(const std::string& path, const std::vector<std::string>& ids);

// "NNNNNN" from an index (6 digits, zero-padded).
std::string kitti_frame_id(int64_t index);

// In-memory parsers used by the readers and the fuzz targets. `name` is used in messages.
std::vector<KittiObject> parse_kitti_objects(const std::string& text, bool result, const std::string& name);
KittiCalibFile parse_kitti_calib(const std::string& text, const std::string& name);
std::vector<std::string> parse_image_set(const std::string& text, const std::string& name);

}  // namespace lsf
