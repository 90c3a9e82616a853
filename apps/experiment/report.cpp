// Results -> tables and figures (report.h).
#include "apps/experiment/report.h"

#include <cmath>
#include <filesystem>

#include "apps/experiment/plots.h"
#include "lib/io/io_util.h"

namespace lsf::exp {

Results collect_results(const Plan& p, const RunOptions& o) {
    Results res;
    for (int s = 0; s < o.seeds; ++s)
        for (const Row& r : p.rows)
            for (const std::string& id : p.eval_domains(r)) {
                const std::string dir = eval_folder(o, r.name, s, id);
                if (!file_exists(dir + "/experiment_done") || !file_exists(dir + "/eval.json")) continue;
                res[{r.name, s, id}] = read_eval_json(dir + "/eval.json", p.cls);
            }
    return res;
}

namespace {

Series series_of(const TableRow& r, const std::vector<std::string>& ids) {
    Series s;
    s.label = r.label + (r.oracle.empty() ? "" : " (Oracle)");
    for (const std::string& id : ids) {
        const auto it = r.cells.find(id);
        const bool has = it != r.cells.end() && it->second.d3.n() > 0;
        s.y.push_back(has ? it->second.d3.mean : NAN);
        s.lo.push_back(has ? it->second.d3.min : NAN);
        s.hi.push_back(has ? it->second.d3.max : NAN);
    }
    return s;
}

}  // namespace

Tables write_reports(const Plan& p, const RunOptions& o, const Results& res) {
    const Tables t = aggregate(p, o.seeds, res);
    std::filesystem::create_directories(o.out);
    write_file_atomic(o.out + "/tables.md", tables_markdown(p, t));
    write_file_atomic(o.out + "/tables.json", tables_json(p, t));
    std::vector<std::string> groups;
    for (const std::string& c : t.columns)
        groups.push_back(p.domain(c).label);
    std::vector<Series> bars;
    for (const TableRow& r : t.rows)
        bars.push_back(series_of(r, t.columns));
    plot_bars(o.out + "/bars.png", p.name + ": " + p.cls + " AP_3D (R40) per domain", groups, bars, "AP_3D (%)");
    if (!t.fig4.domain.empty()) {
        std::vector<Series> lines;
        for (const TableRow& r : t.rows)
            if (r.cells.count(t.fig4.ids[0])) lines.push_back(series_of(r, t.fig4.ids));
        plot_lines(o.out + "/fig4.png",
                   p.name + ": " + p.cls + " AP_3D on " + p.domain(t.fig4.domain).label + " by beam count",
                   t.fig4.x_labels, lines, "AP_3D (%)");
    }
    return t;
}

}  // namespace lsf::exp
