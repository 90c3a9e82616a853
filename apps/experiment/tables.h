// The paper's tables from the evaluations of a plan (LSF Tables II-IV, Fig. 4 data): per row AP_BEV /
// AP_3D per evaluated domain (the domain's DIFFICULTY: KITTI moderate, Waymo / nuScenes overall), the
// average over the table's columns (as the paper's Avg.: source and targets), ST3D's Closed Gap where
// an Oracle row of the domain exists, mean and range (min-max) over seeds and the seed count. Written
// as DIR/tables.md and DIR/tables.json (docs/experiments.md).
#pragma once
#include <array>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "apps/experiment/eval_reader.h"
#include "apps/experiment/plan.h"

namespace lsf::exp {

// (row, seed index, domain id) -> the evaluation's AP.
using Results = std::map<std::tuple<std::string, int, std::string>, ApValues>;

struct Stat {
    std::vector<double> values;  // per seed that has the value, seed order
    double mean = 0, min = 0, max = 0;
    int n() const { return int(values.size()); }
};
Stat make_stat(std::vector<double> values);

struct Cell {
    Stat bev, d3;  // n() == 0: not evaluated
};

struct TableRow {
    std::string name, label, oracle;
    int seeds = 0;
    std::map<std::string, Cell> cells;  // domain id -> AP
    Cell average;  // over the columns (the paper's Avg.: source and targets), per seed, then mean / range
    // Closed Gap in percent (metric 0 = BEV, 1 = 3D) per target domain with an Oracle row, from the
    // seed means of this row, the baseline row and the Oracle row.
    std::map<std::string, std::array<std::optional<double>, 2>> closed_gap;
};

struct Fig4Data {
    std::string domain;                 // "" when no evaluated domain has VARIANTS
    std::vector<std::string> x_labels;  // "64", "32", "32^", ...
    std::vector<std::string> ids;       // the domain ids of the points
};

struct Tables {
    std::vector<std::string> columns;  // evaluated domains (source first when EVAL_SOURCE), no variants
    std::vector<TableRow> rows;        // plan order as written: non-Oracle rows, then Oracle rows
    Fig4Data fig4;
};

// Closed Gap (ST3D): (model - source_only) / (oracle - source_only) x 100; none when |oracle -
// source_only| < 1e-9.
std::optional<double> closed_gap(double model, double source_only, double oracle);

Tables aggregate(const Plan& p, int seeds, const Results& results);
std::string tables_markdown(const Plan& p, const Tables& t);
std::string tables_json(const Plan& p, const Tables& t);

}  // namespace lsf::exp
