// The experiment's figures (docs/experiments.md): DIR/fig4.png, AP_3D against the beam count (LSF
// Fig. 4: 64, 32, 32^, 16, 16^), one line per model row with its seed range as a bar; DIR/bars.png,
// AP_3D per domain as grouped bars (one colour per row) with the seed range. Drawn with cairo (lines,
// rectangles and text in DejaVu Sans through fontconfig), written as PNG through a temporary file +
// rename.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace lsf::exp {

struct Series {
    std::string label;
    std::vector<double> y, lo, hi;  // per x position; NaN = no value
};

struct PlotColor {
    uint8_t r, g, b;
};
// The colour of series i (a fixed palette, repeated): the tests count its pixels.
PlotColor series_color(size_t i);

void plot_lines(const std::string& path, const std::string& title, const std::vector<std::string>& x_labels,
                const std::vector<Series>& series, const std::string& y_label, int width = 800, int height = 500);
void plot_bars(const std::string& path, const std::string& title, const std::vector<std::string>& groups,
               const std::vector<Series>& series, const std::string& y_label, int width = 900, int height = 500);

}  // namespace lsf::exp
