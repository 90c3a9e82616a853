// Bird's-eye-view rendering (see render_bev.h): a point raster, box outlines from
// lib/geometry box_corners (OpenPCDet corner order, 0/1 = front), a 3x5 digit font for scores
// and a libpng writer. Pure CPU, no display needed.
#include "apps/render_bev.h"

#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdio>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"

namespace lsf::app {

Rgb BevImage::at(int col, int row) const {
    LSF_CHECK(col >= 0 && row >= 0 && col < width && row < height, "pixel (%d, %d) outside %dx%d", col, row, width,
              height);
    const uint8_t* p = &rgb[(size_t(row) * size_t(width) + size_t(col)) * 3];
    return {p[0], p[1], p[2]};
}

void BevImage::set(int col, int row, Rgb c) {
    if (col < 0 || row < 0 || col >= width || row >= height) return;
    uint8_t* p = &rgb[(size_t(row) * size_t(width) + size_t(col)) * 3];
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
}

std::array<double, 2> bev_pixel(const BevOptions& o, double x, double y) {
    return {(o.y_max - y) / o.resolution, (o.x_max - x) / o.resolution};
}

// Blue -> cyan -> green -> yellow -> red for t in [0, 1] (clamped).
static Rgb colormap(double t) {
    t = std::clamp(t, 0.0, 1.0) * 4.0;
    int seg = std::min(int(t), 3);
    double f = t - seg;
    auto u = [](double v) { return uint8_t(std::lround(255.0 * v)); };
    switch (seg) {
        case 0: return {0, u(f), 255};
        case 1: return {0, 255, u(1 - f)};
        case 2: return {u(f), 255, 0};
        default: return {255, u(1 - f), 0};
    }
}

void draw_line(BevImage& img, double c0, double r0, double c1, double r1, Rgb c) {
    double len = std::max(std::fabs(c1 - c0), std::fabs(r1 - r0));
    if (!std::isfinite(len) || len > 1e5) return;  // far outside: nothing sensible to draw
    int steps = std::max(1, int(std::ceil(len)));
    for (int s = 0; s <= steps; ++s) {
        double t = double(s) / steps;
        img.set(int(std::floor(c0 + t * (c1 - c0))), int(std::floor(r0 + t * (r1 - r0))), c);
    }
}

// A 2-pixel pen: the line and its neighbour to the right and below.
static void draw_thick_line(BevImage& img, double c0, double r0, double c1, double r1, Rgb c) {
    draw_line(img, c0, r0, c1, r1, c);
    draw_line(img, c0 + 1, r0, c1 + 1, r1, c);
    draw_line(img, c0, r0 + 1, c1, r1 + 1, c);
}

void draw_box(BevImage& img, const BevOptions& o, const Box3D& box, Rgb c) {
    Corners k = box_corners(box);
    std::array<std::array<double, 2>, 4> px;
    for (int i = 0; i < 4; ++i) px[size_t(i)] = bev_pixel(o, k[size_t(i)][0], k[size_t(i)][1]);
    for (int i = 0; i < 4; ++i) {
        const auto& a = px[size_t(i)];
        const auto& b = px[size_t((i + 1) % 4)];
        draw_thick_line(img, a[0], a[1], b[0], b[1], c);
    }
    // Heading tick: centre -> middle of the front edge (corners 0 and 1 are at +l/2).
    auto ctr = bev_pixel(o, box.x, box.y);
    draw_thick_line(img, ctr[0], ctr[1], 0.5 * (px[0][0] + px[1][0]), 0.5 * (px[0][1] + px[1][1]), c);
}

// 3x5 glyphs, one row per 3-bit number (MSB = left column).
static const uint8_t* glyph(char ch) {
    static const uint8_t digits[10][5] = {{7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7},
                                          {5, 5, 7, 1, 1}, {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1},
                                          {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7}};
    static const uint8_t dot[5] = {0, 0, 0, 0, 2}, minus[5] = {0, 0, 7, 0, 0}, m[5] = {0, 0, 6, 7, 5},
                         space[5] = {0, 0, 0, 0, 0};
    if (ch >= '0' && ch <= '9') return digits[ch - '0'];
    if (ch == '.') return dot;
    if (ch == '-') return minus;
    if (ch == 'm') return m;
    return space;
}

void draw_text(BevImage& img, int col, int row, const std::string& s, Rgb c, int scale) {
    for (size_t i = 0; i < s.size(); ++i) {
        const uint8_t* g = glyph(s[i]);
        int x0 = col + int(i) * 4 * scale;
        for (int gy = 0; gy < 5; ++gy)
            for (int gx = 0; gx < 3; ++gx)
                if (g[gy] & (4 >> gx))
                    for (int dy = 0; dy < scale; ++dy)
                        for (int dx = 0; dx < scale; ++dx) img.set(x0 + gx * scale + dx, row + gy * scale + dy, c);
    }
}

static void draw_grid(BevImage& img, const BevOptions& o) {
    if (o.grid_step <= 0) return;
    for (double x = std::ceil(o.x_min / o.grid_step) * o.grid_step; x <= o.x_max; x += o.grid_step) {
        double r = bev_pixel(o, x, 0)[1];
        draw_line(img, 0, r, img.width - 1, r, o.grid);
    }
    for (double y = std::ceil(o.y_min / o.grid_step) * o.grid_step; y <= o.y_max; y += o.grid_step) {
        double c = bev_pixel(o, 0, y)[0];
        draw_line(img, c, 0, c, img.height - 1, o.grid);
    }
}

static void draw_scale_bar(BevImage& img, const BevOptions& o) {
    double metres = o.grid_step > 0 ? o.grid_step : 10.0;
    int len = int(std::lround(metres / o.resolution));
    int row = img.height - 12, col = 10;
    for (int t = 0; t < 3; ++t) draw_line(img, col, row + t, col + len, row + t, o.text);
    draw_line(img, col, row - 4, col, row + 2, o.text);
    draw_line(img, col + len, row - 4, col + len, row + 2, o.text);
    draw_text(img, col + len + 6, row - 4, strprintf("%gm", metres), o.text, 2);
}

BevImage render_bev(const PointCloud& points, const std::vector<Box3D>& gt_boxes, const std::vector<Box3D>& det_boxes,
                    const std::vector<double>& det_scores, const BevOptions& o) {
    LSF_CHECK(o.resolution > 0 && o.x_max > o.x_min && o.y_max > o.y_min, "render_bev: bad range or resolution");
    LSF_CHECK(det_scores.empty() || det_scores.size() == det_boxes.size(), "render_bev: %zu scores for %zu boxes",
              det_scores.size(), det_boxes.size());
    BevImage img;
    img.width = int(std::lround((o.y_max - o.y_min) / o.resolution));
    img.height = int(std::lround((o.x_max - o.x_min) / o.resolution));
    LSF_CHECK(img.width > 0 && img.height > 0 && int64_t(img.width) * img.height <= (int64_t(1) << 28),
              "render_bev: image size %d x %d out of range", img.width, img.height);
    img.rgb.resize(size_t(img.width) * size_t(img.height) * 3);
    for (size_t i = 0; i < img.rgb.size(); i += 3) {
        img.rgb[i] = o.background.r;
        img.rgb[i + 1] = o.background.g;
        img.rgb[i + 2] = o.background.b;
    }
    draw_grid(img, o);
    LSF_CHECK(o.shade == BevShade::Height || points.dim >= 4, "render_bev: intensity shading needs 4 columns");
    for (int64_t i = 0; i < points.size(); ++i) {
        const float* p = points.point(i);
        auto px = bev_pixel(o, p[0], p[1]);
        if (!(px[0] >= 0 && px[1] >= 0 && px[0] < img.width && px[1] < img.height)) continue;
        double t = o.shade == BevShade::Height ? (p[2] - o.z_min) / (o.z_max - o.z_min) : p[3] / o.intensity_max;
        img.set(int(px[0]), int(px[1]), colormap(t));
    }
    for (const Box3D& b : gt_boxes) draw_box(img, o, b, o.gt);
    for (size_t i = 0; i < det_boxes.size(); ++i) {
        if (!det_scores.empty() && det_scores[i] < o.min_score) continue;
        draw_box(img, o, det_boxes[i], o.det);
        if (det_scores.empty()) continue;
        Corners k = box_corners(det_boxes[i]);  // label beside the topmost corner
        double best_r = 1e30, best_c = 0;
        for (int j = 0; j < 4; ++j) {
            auto px = bev_pixel(o, k[size_t(j)][0], k[size_t(j)][1]);
            if (px[1] < best_r) best_r = px[1], best_c = px[0];
        }
        if (std::fabs(best_r) < 1e6 && std::fabs(best_c) < 1e6)
            draw_text(img, int(best_c) + 4, int(best_r) - 12, strprintf("%.2f", det_scores[i]), o.det, 2);
    }
    if (o.scale_bar) draw_scale_bar(img, o);
    return img;
}

void write_png_atomic(const std::string& path, const BevImage& img) {
    LSF_CHECK(img.width > 0 && img.height > 0 && img.rgb.size() == size_t(img.width) * size_t(img.height) * 3,
              "%s: malformed image", path.c_str());
    std::string tmp = path + ".tmp." + std::to_string(getpid());
    FILE* f = std::fopen(tmp.c_str(), "wb");
    LSF_CHECK(f, "%s: cannot create", tmp.c_str());
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info || setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        std::fclose(f);
        std::remove(tmp.c_str());
        LSF_FAIL("%s: libpng failed to write", path.c_str());
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, png_uint_32(img.width), png_uint_32(img.height), 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int r = 0; r < img.height; ++r)
        png_write_row(png, const_cast<png_bytep>(&img.rgb[size_t(r) * size_t(img.width) * 3]));
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    bool ok = std::fclose(f) == 0;
    if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        LSF_FAIL("%s: cannot write or rename from %s", path.c_str(), tmp.c_str());
    }
}

void write_ppm_atomic(const std::string& path, const BevImage& img) {
    std::string s = strprintf("P6\n%d %d\n255\n", img.width, img.height);
    s.append(reinterpret_cast<const char*>(img.rgb.data()), img.rgb.size());
    write_file_atomic(path, s);
}

void write_image_atomic(const std::string& path, const BevImage& img) {
    auto ends = [&](const char* e) {
        std::string x = e;
        return path.size() >= x.size() && path.compare(path.size() - x.size(), x.size(), x) == 0;
    };
    if (ends(".png")) return write_png_atomic(path, img);
    if (ends(".ppm")) return write_ppm_atomic(path, img);
    LSF_FAIL("%s: unknown picture format (use .png or .ppm)", path.c_str());
}

BevImage side_by_side(const std::vector<BevImage>& panels, int gap, Rgb fill) {
    LSF_CHECK(!panels.empty(), "side_by_side: no panels");
    BevImage out;
    out.height = panels[0].height;
    for (size_t k = 0; k < panels.size(); ++k) {
        LSF_CHECK(panels[k].height == out.height, "side_by_side: panel %zu is %d pixels high, not %d", k,
                  panels[k].height, out.height);
        out.width += panels[k].width + (k ? gap : 0);
    }
    out.rgb.resize(size_t(out.width) * size_t(out.height) * 3);
    for (int r = 0; r < out.height; ++r)
        for (int c = 0; c < out.width; ++c) out.set(c, r, fill);
    int col0 = 0;
    for (const BevImage& p : panels) {
        for (int r = 0; r < p.height; ++r)
            for (int c = 0; c < p.width; ++c) out.set(col0 + c, r, p.at(c, r));
        col0 += p.width + gap;
    }
    return out;
}

}  // namespace lsf::app
