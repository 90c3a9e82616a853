// Headless bird's-eye-view pictures (docs/io.md; answers mmdetection3d#844, OpenPCDet#345):
// points shaded by height or intensity, ground-truth boxes (green) and detections (red) as
// oriented rectangles with a heading tick, detection scores in a tiny built-in digit font,
// a metre grid and a scale bar. Used by `lsf render`, `lsf test --render` and the main job.
// Image axes: up = LiDAR +x (forward), left = LiDAR +y (left); one pixel = resolution metres.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lib/geometry/box.h"
#include "lib/io/point_cloud.h"

namespace lsf::app {

struct Rgb {
    uint8_t r = 0, g = 0, b = 0;
    bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
    bool operator!=(const Rgb& o) const { return !(*this == o); }
};

// (height, width, 3) uint8 RGB, row-major, row 0 = the far end (x_max).
struct BevImage {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;

    Rgb at(int col, int row) const;
    void set(int col, int row, Rgb c);  // ignores pixels outside the image
};

enum class BevShade { Height, Intensity };

struct BevOptions {
    double x_min = 0, x_max = 70.4, y_min = -40, y_max = 40;  // metres (OpenPCDet KITTI range)
    double z_min = -3, z_max = 1;       // height colour scale (Height shading)
    double intensity_max = 1.0;         // intensity colour scale (KITTI 1, nuScenes 255)
    double resolution = 0.1;            // metres per pixel
    BevShade shade = BevShade::Height;
    double grid_step = 10;              // metres between grid lines (0 = no grid)
    bool scale_bar = true;
    double min_score = 0;               // detections below are not drawn
    Rgb background{16, 16, 16}, grid{56, 56, 56}, gt{40, 230, 60}, det{255, 60, 60}, text{255, 255, 255};
};

// Pixel column / row of a LiDAR (x, y); may lie outside the image.
std::array<double, 2> bev_pixel(const BevOptions& o, double x, double y);

// det_scores: one per detection, or empty (no score labels).
BevImage render_bev(const PointCloud& points, const std::vector<Box3D>& gt_boxes,
                    const std::vector<Box3D>& det_boxes, const std::vector<double>& det_scores,
                    const BevOptions& options = {});

// Images of equal height next to each other, left to right, `gap` pixels of `fill` between them.
BevImage side_by_side(const std::vector<BevImage>& panels, int gap, Rgb fill);

// Drawing primitives (exposed for other pictures, e.g. range images).
void draw_line(BevImage& img, double c0, double r0, double c1, double r1, Rgb c);
void draw_box(BevImage& img, const BevOptions& o, const Box3D& box, Rgb c);
// Digits, '.', '-', 'm' and ' ' in a 3x5 font scaled by `scale`; (col, row) = top-left.
void draw_text(BevImage& img, int col, int row, const std::string& s, Rgb c, int scale = 2);

// PNG via libpng / binary PPM (P6), both through a temporary file + rename.
void write_png_atomic(const std::string& path, const BevImage& img);
void write_ppm_atomic(const std::string& path, const BevImage& img);
// Picks PNG or PPM from the extension (.png, .ppm).
void write_image_atomic(const std::string& path, const BevImage& img);

}  // namespace lsf::app
