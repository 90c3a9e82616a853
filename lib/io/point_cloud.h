// Point clouds in memory and on disk: raw float32 .bin (KITTI N x 4, nuScenes N x 5 with the ring
// as 5th column, Waymo-converted N x 6), PCD v0.7 (ascii / binary) and PLY (ascii / binary LE).
// The point dimension comes from the format or the caller, never from the file size
// (docs/io.md). Readers throw lsf::Error naming the file and the byte offset or
// line; writers go through a temporary file + rename (io_util.h).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lib/geometry/box.h"

namespace lsf {

// (N, dim) float32 row-major; columns 0..3 are x, y, z, intensity (KITTI reflectance in [0, 1],
// nuScenes intensity 0..255 as read). ring is (N,) beam index or empty when unknown.
struct PointCloud {
    int dim = 4;
    std::vector<float> data;
    std::vector<uint8_t> ring;

    int64_t size() const { return dim > 0 ? int64_t(data.size()) / dim : 0; }
    bool has_ring() const { return !ring.empty(); }
    const float* point(int64_t i) const { return data.data() + i * dim; }
    float* point(int64_t i) { return data.data() + i * dim; }
};

// Keeps the points (and their rings) whose keep[i] is set, in order; keep has pc.size() entries.
void keep_points(PointCloud& pc, const std::vector<char>& keep);

// How a file is read. Auto picks by extension: .pcd -> Pcd, .ply -> Ply, *.pcd.bin -> NuscenesBin,
// .bin -> KittiBin (4 floats). RawBin needs an explicit dim.
enum class PointFormat { Auto, KittiBin, NuscenesBin, RawBin, Pcd, Ply };
PointFormat point_format_from_name(const std::string& name);  // "kitti", "nuscenes", "bin", "pcd", "ply", "auto"
PointFormat point_format_for_path(const std::string& path);   // resolves Auto by extension

// Raw little-endian float32, no header. Errors: size not a multiple of 4*dim, empty file,
// NaN/Inf (byte offset of the bad value).
PointCloud read_points_bin(const std::string& path, int dim);
void write_points_bin(const std::string& path, const PointCloud& pc);

// nuScenes .pcd.bin: N x 5 float32; the 5th float (ring 0..31, must be an integer 0..255) is moved
// into pc.ring, so the result has dim 4. The writer puts it back (ring must be present).
PointCloud read_nuscenes_bin(const std::string& path);
void write_nuscenes_bin(const std::string& path, const PointCloud& pc);

// PCD v0.7, DATA ascii or binary (binary_compressed is rejected with a clear error). Fields are
// mapped by name: x y z required, intensity optional (0 when absent), ring optional (-> pc.ring);
// other fields (e.g. time, padding "_") are skipped. Points with a non-finite x/y/z are dropped
// (organised clouds); a non-finite intensity is an error. Result dim = 4.
PointCloud read_pcd(const std::string& path);
void write_pcd(const std::string& path, const PointCloud& pc, bool binary = true);

// PLY: ascii 1.0 or binary_little_endian 1.0; element vertex with x y z [intensity] [ring]
// (any scalar types); other elements after vertex are ignored. Result dim = 4.
PointCloud read_ply(const std::string& path);
// Writes x y z intensity [uchar ring]; edges (pairs of vertex indices) become `element edge`.
void write_ply(const std::string& path, const PointCloud& pc, bool binary = true,
               const std::vector<std::pair<int, int>>& edges = {});

// Points plus the 12 edges of each box (8 corner vertices appended after the points, intensity 0,
// ring 0) for MeshLab / CloudCompare: a LiDAR-frame export of a frame and its boxes.
void write_ply_with_boxes(const std::string& path, const PointCloud& pc, const std::vector<Box3D>& boxes,
                          bool binary = true);

// Dispatch on the format; dim is used by RawBin only (and must match KittiBin's 4 when given).
PointCloud read_point_cloud(const std::string& path, PointFormat fmt = PointFormat::Auto, int dim = 0);
void write_point_cloud(const std::string& path, const PointCloud& pc, PointFormat fmt = PointFormat::Auto);

// In-memory parsers behind the readers (used by the fuzz targets). `name` is used in messages.
PointCloud parse_points_bin(const uint8_t* bytes, size_t n, int dim, const std::string& name);
PointCloud parse_nuscenes_bin(const uint8_t* bytes, size_t n, const std::string& name);
PointCloud parse_pcd(const uint8_t* bytes, size_t n, const std::string& name);
PointCloud parse_ply(const uint8_t* bytes, size_t n, const std::string& name);

}  // namespace lsf
