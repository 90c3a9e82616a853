// Line and bar charts with cairo (plots.h). Bars are filled with antialiasing off, so their pixels
// carry the series colour exactly; lines are 3 px wide and antialiased.
#include "apps/experiment/plots.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf::exp {

namespace {

const PlotColor kPalette[] = {{31, 119, 180},  {214, 39, 40}, {44, 160, 44},   {255, 127, 14},
                              {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {23, 190, 207}};

void set_color(cairo_t* cr, PlotColor c) {
    cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

cairo_status_t append(void* closure, const unsigned char* data, unsigned int n) {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), n);
    return CAIRO_STATUS_SUCCESS;
}

// The frame shared by both charts: white page, title, y axis 0..top with grid lines and labels.
struct Frame {
    double left = 70, right, top = 50, bottom, y_max;
    double y(double v) const { return bottom - (bottom - top) * v / y_max; }
};

double nice_max(const std::vector<Series>& series) {
    double m = 0;
    for (const Series& s : series)
        for (size_t i = 0; i < s.y.size(); ++i)
            for (double v : {s.y[i], i < s.hi.size() ? s.hi[i] : NAN})
                if (std::isfinite(v)) m = std::max(m, v);
    return std::max(10.0, std::ceil(m * 1.05 / 10.0) * 10.0);  // headroom for the value labels
}

void text(cairo_t* cr, const std::string& s, double x, double y, double size, double align_x, double align_y) {
    cairo_set_font_size(cr, size);
    cairo_text_extents_t e;
    cairo_text_extents(cr, s.c_str(), &e);
    cairo_move_to(cr, x - e.width * align_x - e.x_bearing, y - e.height * align_y - e.y_bearing);
    cairo_show_text(cr, s.c_str());
}

Frame draw_frame(cairo_t* cr, int w, int h, const std::string& title, const std::string& y_label, double y_max,
                 double legend_width) {
    Frame f;
    f.right = w - 20 - legend_width;
    f.bottom = h - 60;
    f.y_max = y_max;
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, title, w / 2.0, 25, 16, 0.5, 0.5);
    const double step = y_max > 50 ? 20 : y_max > 20 ? 10 : y_max > 10 ? 5 : 2;
    cairo_set_line_width(cr, 1);
    for (double v = 0; v <= y_max + 1e-9; v += step) {
        cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
        cairo_move_to(cr, f.left, std::floor(f.y(v)) + 0.5);
        cairo_line_to(cr, f.right, std::floor(f.y(v)) + 0.5);
        cairo_stroke(cr);
        cairo_set_source_rgb(cr, 0, 0, 0);
        text(cr, strprintf("%.0f", v), f.left - 8, f.y(v), 12, 1, 0.5);
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, f.left + 0.5, f.top);
    cairo_line_to(cr, f.left + 0.5, f.bottom + 0.5);
    cairo_line_to(cr, f.right, f.bottom + 0.5);
    cairo_stroke(cr);
    cairo_save(cr);
    cairo_translate(cr, 20, (f.top + f.bottom) / 2);
    cairo_rotate(cr, -M_PI / 2);
    text(cr, y_label, 0, 0, 13, 0.5, 0.5);
    cairo_restore(cr);
    return f;
}

void legend(cairo_t* cr, const Frame& f, const std::vector<Series>& series) {
    for (size_t i = 0; i < series.size(); ++i) {
        const double y = f.top + 10 + 24.0 * double(i);
        cairo_set_antialias(cr, CAIRO_ANTIALIAS_NONE);
        set_color(cr, series_color(i));
        cairo_rectangle(cr, f.right + 20, y - 7, 16, 14);
        cairo_fill(cr);
        cairo_set_antialias(cr, CAIRO_ANTIALIAS_DEFAULT);
        cairo_set_source_rgb(cr, 0, 0, 0);
        text(cr, series[i].label, f.right + 42, y, 12, 0, 0.5);
    }
}

void write_surface(cairo_surface_t* s, const std::string& path) {
    std::string png;
    const cairo_status_t st = cairo_surface_write_to_png_stream(s, append, &png);
    LSF_CHECK(st == CAIRO_STATUS_SUCCESS, "%s: PNG encoding failed: %s", path.c_str(), cairo_status_to_string(st));
    write_file_atomic(path, png);
}

double legend_width(const std::vector<Series>& series) {
    size_t n = 0;
    for (const Series& s : series)
        n = std::max(n, s.label.size());
    return 50 + 7.5 * double(n);
}

void error_bar(cairo_t* cr, double x, double lo, double hi, const Frame& f) {
    if (!std::isfinite(lo) || !std::isfinite(hi) || hi <= lo) return;
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_set_line_width(cr, 1.5);
    cairo_move_to(cr, x, f.y(lo));
    cairo_line_to(cr, x, f.y(hi));
    cairo_move_to(cr, x - 4, f.y(lo));
    cairo_line_to(cr, x + 4, f.y(lo));
    cairo_move_to(cr, x - 4, f.y(hi));
    cairo_line_to(cr, x + 4, f.y(hi));
    cairo_stroke(cr);
}

}  // namespace

PlotColor series_color(size_t i) {
    return kPalette[i % (sizeof kPalette / sizeof kPalette[0])];
}

void plot_lines(const std::string& path, const std::string& title, const std::vector<std::string>& x_labels,
                const std::vector<Series>& series, const std::string& y_label, int width, int height) {
    LSF_CHECK(!x_labels.empty(), "%s: a line plot needs x positions", path.c_str());
    cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
    cairo_t* cr = cairo_create(s);
    const Frame f = draw_frame(cr, width, height, title, y_label, nice_max(series), legend_width(series));
    const double n = double(x_labels.size());
    auto x_of = [&](size_t i) { return f.left + (f.right - f.left) * (double(i) + 0.5) / n; };
    cairo_set_source_rgb(cr, 0, 0, 0);
    for (size_t i = 0; i < x_labels.size(); ++i)
        text(cr, x_labels[i], x_of(i), f.bottom + 18, 13, 0.5, 0.5);
    text(cr, "beams (^: every 2nd point per beam)", (f.left + f.right) / 2, f.bottom + 42, 12, 0.5, 0.5);
    for (size_t k = 0; k < series.size(); ++k) {
        const Series& se = series[k];
        for (size_t i = 0; i < se.y.size() && i < x_labels.size(); ++i)
            if (i < se.lo.size() && i < se.hi.size()) error_bar(cr, x_of(i), se.lo[i], se.hi[i], f);
        set_color(cr, series_color(k));
        cairo_set_line_width(cr, 3);
        bool pen = false;
        for (size_t i = 0; i < se.y.size() && i < x_labels.size(); ++i) {
            if (!std::isfinite(se.y[i])) {
                pen = false;
                continue;
            }
            if (pen)
                cairo_line_to(cr, x_of(i), f.y(se.y[i]));
            else
                cairo_move_to(cr, x_of(i), f.y(se.y[i]));
            pen = true;
        }
        cairo_stroke(cr);
        for (size_t i = 0; i < se.y.size() && i < x_labels.size(); ++i)
            if (std::isfinite(se.y[i])) {
                cairo_arc(cr, x_of(i), f.y(se.y[i]), 5, 0, 2 * M_PI);
                cairo_fill(cr);
            }
    }
    legend(cr, f, series);
    cairo_destroy(cr);
    write_surface(s, path);
    cairo_surface_destroy(s);
}

void plot_bars(const std::string& path, const std::string& title, const std::vector<std::string>& groups,
               const std::vector<Series>& series, const std::string& y_label, int width, int height) {
    LSF_CHECK(!groups.empty() && !series.empty(), "%s: a bar chart needs groups and series", path.c_str());
    cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
    cairo_t* cr = cairo_create(s);
    const Frame f = draw_frame(cr, width, height, title, y_label, nice_max(series), legend_width(series));
    const double gw = (f.right - f.left) / double(groups.size());
    const double bw = std::floor(gw * 0.8 / double(series.size()));
    for (size_t g = 0; g < groups.size(); ++g) {
        const double x0 = f.left + gw * double(g) + gw * 0.1;
        cairo_set_source_rgb(cr, 0, 0, 0);
        text(cr, groups[g], f.left + gw * (double(g) + 0.5), f.bottom + 18, 13, 0.5, 0.5);
        for (size_t k = 0; k < series.size(); ++k) {
            const Series& se = series[k];
            if (g >= se.y.size() || !std::isfinite(se.y[g])) continue;
            const double xl = std::floor(x0 + bw * double(k)), top = std::round(f.y(se.y[g]));
            cairo_set_antialias(cr, CAIRO_ANTIALIAS_NONE);
            set_color(cr, series_color(k));
            cairo_rectangle(cr, xl + 1, top, bw - 2, std::round(f.bottom) - top);
            cairo_fill(cr);
            cairo_set_antialias(cr, CAIRO_ANTIALIAS_DEFAULT);
            if (g < se.lo.size() && g < se.hi.size()) error_bar(cr, xl + bw / 2, se.lo[g], se.hi[g], f);
            cairo_set_source_rgb(cr, 0, 0, 0);
            text(cr, strprintf("%.1f", se.y[g]), xl + bw / 2, top - 10, 10, 0.5, 0.5);
        }
    }
    legend(cr, f, series);
    cairo_destroy(cr);
    write_surface(s, path);
    cairo_surface_destroy(s);
}

}  // namespace lsf::exp
