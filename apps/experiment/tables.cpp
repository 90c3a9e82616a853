// Aggregation and formatting of the experiment tables (tables.h).
#include "apps/experiment/tables.h"

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"

namespace lsf::exp {

namespace {

bool is_column(const Tables& t, const std::string& d) {
    return std::find(t.columns.begin(), t.columns.end(), d) != t.columns.end();
}

// One domain id's cell of a row: the AP of each seed that has it.
Cell make_cell(const Plan& p, const Row& r, int seeds, const std::string& id, const Results& res) {
    const Domain& d = p.domain(id.substr(0, id.find('@')));
    std::vector<double> bev, d3;
    for (int s = 0; s < seeds; ++s) {
        const auto it = res.find({r.name, s, id});
        if (it == res.end()) continue;
        const std::string src = strprintf("eval of %s seed %d on %s", r.name.c_str(), s, id.c_str());
        bev.push_back(it->second.get("bev", d.difficulty, src));
        d3.push_back(it->second.get("3d", d.difficulty, src));
    }
    return {make_stat(bev), make_stat(d3)};
}

// Per seed: the mean over the table's columns (the paper's Avg.: source and targets) when the seed has
// all of them.
Cell average_cell(const Plan& p, const std::vector<std::string>& columns, const Row& r, int seeds, const Results& res) {
    std::vector<double> bev, d3;
    for (int s = 0; s < seeds; ++s) {
        double b = 0, t = 0;
        bool all = true;
        for (const std::string& id : columns) {
            const auto it = res.find({r.name, s, id});
            if (it == res.end()) {
                all = false;
                break;
            }
            const std::string src = strprintf("eval of %s seed %d on %s", r.name.c_str(), s, id.c_str());
            b += it->second.get("bev", p.domain(id).difficulty, src);
            t += it->second.get("3d", p.domain(id).difficulty, src);
        }
        if (!all) continue;
        bev.push_back(b / double(columns.size()));
        d3.push_back(t / double(columns.size()));
    }
    return {make_stat(bev), make_stat(d3)};
}

std::string fmt_stat(const Stat& s) {
    if (s.n() == 0) return "-";
    if (s.n() == 1) return strprintf("%.2f", s.mean);
    return strprintf("%.2f (%.2f-%.2f)", s.mean, s.min, s.max);
}

std::string fmt_gap(const std::optional<double>& g) {
    return g ? strprintf("%+.1f %%", *g) : "-";
}

std::string json_str(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') o += '\\';
        if (static_cast<unsigned char>(c) < 0x20) {
            o += strprintf("\\u%04x", c);
            continue;
        }
        o += c;
    }
    return o + "\"";
}

std::string json_num(double v) {
    return std::isfinite(v) ? strprintf("%.6g", v) : "null";
}

std::string json_stat(const Stat& s) {
    if (s.n() == 0) return "null";
    std::string v;
    for (double x : s.values)
        v += (v.empty() ? "" : ", ") + json_num(x);
    return strprintf("{\"mean\": %s, \"min\": %s, \"max\": %s, \"n\": %d, \"values\": [%s]}", json_num(s.mean).c_str(),
                     json_num(s.min).c_str(), json_num(s.max).c_str(), s.n(), v.c_str());
}

std::string json_gap(const std::array<std::optional<double>, 2>& g) {
    return strprintf("{\"bev\": %s, \"3d\": %s}", g[0] ? json_num(*g[0]).c_str() : "null",
                     g[1] ? json_num(*g[1]).c_str() : "null");
}

}  // namespace

Stat make_stat(std::vector<double> values) {
    Stat s;
    s.values = std::move(values);
    if (s.values.empty()) return s;
    double sum = 0;
    s.min = s.max = s.values[0];
    for (double v : s.values) {
        sum += v;
        s.min = std::min(s.min, v);
        s.max = std::max(s.max, v);
    }
    s.mean = sum / double(s.values.size());
    return s;
}

std::optional<double> closed_gap(double model, double source_only, double oracle) {
    if (std::fabs(oracle - source_only) < 1e-9) return std::nullopt;
    return (model - source_only) / (oracle - source_only) * 100.0;
}

Tables aggregate(const Plan& p, int seeds, const Results& res) {
    Tables t;
    if (p.eval_source) t.columns.push_back(p.source);
    for (const std::string& d : p.targets)
        if (!is_column(t, d)) t.columns.push_back(d);
    std::vector<const Row*> order;
    for (const Row& r : p.rows)
        if (r.oracle.empty()) order.push_back(&r);
    for (const Row& r : p.rows)
        if (!r.oracle.empty()) order.push_back(&r);
    for (const Row* r : order) {
        TableRow tr;
        tr.name = r->name, tr.label = r->label, tr.oracle = r->oracle, tr.seeds = seeds;
        for (const std::string& id : p.eval_domains(*r))
            tr.cells[id] = make_cell(p, *r, seeds, id, res);
        if (r->oracle.empty()) tr.average = average_cell(p, t.columns, *r, seeds, res);
        t.rows.push_back(tr);
    }
    // Closed Gap from the seed means of the row, the baseline and the domain's Oracle row.
    const TableRow* base = nullptr;
    for (const TableRow& r : t.rows)
        if (r.name == p.baseline) base = &r;
    auto oracle_of = [&](const std::string& d) -> const TableRow* {
        for (const TableRow& r : t.rows)
            if (r.oracle == d) return &r;
        return nullptr;
    };
    for (TableRow& r : t.rows) {
        if (!r.oracle.empty() || !base) continue;
        for (const std::string& d : p.targets) {
            const TableRow* o = oracle_of(d);
            const Cell* oc = o && o->cells.count(d) ? &o->cells.at(d) : nullptr;
            const Cell& bc = base->cells.at(d);
            const Cell& mc = r.cells.at(d);
            std::array<std::optional<double>, 2> g;
            for (int m = 0; m < 2; ++m) {
                if (!oc) continue;
                const Stat& os = m ? oc->d3 : oc->bev;
                const Stat& bs = m ? bc.d3 : bc.bev;
                const Stat& ms = m ? mc.d3 : mc.bev;
                if (os.n() == 0 || bs.n() == 0 || ms.n() == 0) continue;
                g[size_t(m)] = closed_gap(ms.mean, bs.mean, os.mean);
            }
            if (oc) r.closed_gap[d] = g;
        }
    }
    for (const std::string& c : t.columns) {
        const Domain& d = p.domain(c);
        if (d.variants.empty()) continue;
        t.fig4.domain = c;
        t.fig4.x_labels.push_back(d.beams_label);
        t.fig4.ids.push_back(c);
        for (const Variant& v : d.variants) {
            t.fig4.x_labels.push_back(v.label);
            t.fig4.ids.push_back(variant_id(d, v));
        }
        break;
    }
    return t;
}

std::string tables_markdown(const Plan& p, const Tables& t) {
    bool any_gap = false;
    for (const TableRow& r : t.rows)
        any_gap |= !r.closed_gap.empty();
    std::string s = "# " + p.name + "\n\n";
    if (!p.description.empty()) s += p.description + "\n\n";
    s += strprintf("%s AP_R40 (%%) at IoU 0.7, AP_BEV / AP_3D; source domain %s; mean (min-max) over seeds. ",
                   p.cls.c_str(), p.domain(p.source).label.c_str());
    s += "Difficulty per domain:";
    for (const std::string& c : t.columns)
        s += " " + p.domain(c).label + " " + p.domain(c).difficulty + ";";
    s += any_gap ? " Closed Gap (ST3D) against " + p.row(p.baseline).label + " and the Oracle row.\n\n" : "\n\n";
    std::string head = "| Model | seeds |", rule = "|---|---|";
    for (const std::string& c : t.columns) {
        const bool gap = c != p.source || !p.eval_source;
        head += " " + p.domain(c).label + " AP_BEV | AP_3D |" + (any_gap && gap ? " Closed Gap BEV / 3D |" : "");
        rule += "---|---|" + std::string(any_gap && gap ? "---|" : "");
    }
    head += " Average AP_BEV | AP_3D |";
    rule += "---|---|";
    s += head + "\n" + rule + "\n";
    for (const TableRow& r : t.rows) {
        s += "| " + r.label + (r.oracle.empty() ? "" : " (Oracle)") + " | " + std::to_string(r.seeds) + " |";
        for (const std::string& c : t.columns) {
            const auto it = r.cells.find(c);
            s += " " + (it == r.cells.end() ? "-" : fmt_stat(it->second.bev)) + " | " +
                 (it == r.cells.end() ? "-" : fmt_stat(it->second.d3)) + " |";
            if (any_gap && (c != p.source || !p.eval_source)) {
                const auto g = r.closed_gap.find(c);
                s += g == r.closed_gap.end() ? " - |"
                                             : " " + fmt_gap(g->second[0]) + " / " + fmt_gap(g->second[1]) + " |";
            }
        }
        s += " " + fmt_stat(r.average.bev) + " | " + fmt_stat(r.average.d3) + " |";
        s += "\n";
    }
    if (!t.fig4.domain.empty()) {
        s += "\n## AP_3D by beam count on " + p.domain(t.fig4.domain).label + " (Fig. 4)\n\n| Model |";
        std::string r2 = "|---|";
        for (const std::string& x : t.fig4.x_labels)
            s += " " + x + " |", r2 += "---|";
        s += "\n" + r2 + "\n";
        for (const TableRow& r : t.rows) {
            if (!r.cells.count(t.fig4.ids[0])) continue;
            s += "| " + r.label + " |";
            for (const std::string& id : t.fig4.ids)
                s += " " + (r.cells.count(id) ? fmt_stat(r.cells.at(id).d3) : std::string("-")) + " |";
            s += "\n";
        }
    }
    return s;
}

std::string tables_json(const Plan& p, const Tables& t) {
    std::string s = "{\n  \"plan\": " + json_str(p.name) + ",\n  \"class\": " + json_str(p.cls) +
                    ",\n  \"metric\": \"AP_R40\",\n  \"source\": " + json_str(p.source) +
                    ",\n  \"baseline\": " + json_str(p.baseline) + ",\n  \"targets\": [";
    for (size_t i = 0; i < p.targets.size(); ++i)
        s += (i ? ", " : "") + json_str(p.targets[i]);
    s += "],\n  \"columns\": [";
    for (size_t i = 0; i < t.columns.size(); ++i)
        s += (i ? ", " : "") + json_str(t.columns[i]);
    s += "],\n  \"difficulty\": {";
    for (size_t i = 0; i < t.columns.size(); ++i)
        s += (i ? ", " : "") + json_str(t.columns[i]) + ": " + json_str(p.domain(t.columns[i]).difficulty);
    s += "},\n  \"rows\": [\n";
    for (size_t i = 0; i < t.rows.size(); ++i) {
        const TableRow& r = t.rows[i];
        s += "    {\"name\": " + json_str(r.name) + ", \"label\": " + json_str(r.label) +
             ", \"oracle\": " + (r.oracle.empty() ? std::string("null") : json_str(r.oracle)) +
             ", \"seeds\": " + std::to_string(r.seeds) + ",\n     \"domains\": {";
        size_t k = 0;
        for (const auto& [id, c] : r.cells)
            s += std::string(k++ ? ",\n                 " : "") + json_str(id) + ": {\"bev\": " + json_stat(c.bev) +
                 ", \"3d\": " + json_stat(c.d3) + "}";
        s += "},\n     \"average\": {\"bev\": " + json_stat(r.average.bev) + ", \"3d\": " + json_stat(r.average.d3) +
             "},\n     \"closed_gap\": {";
        k = 0;
        for (const auto& [d, g] : r.closed_gap)
            s += std::string(k++ ? ", " : "") + json_str(d) + ": " + json_gap(g);
        s += std::string("}}") + (i + 1 < t.rows.size() ? ",\n" : "\n");
    }
    s += "  ]";
    if (!t.fig4.domain.empty()) {
        s += ",\n  \"fig4\": {\"domain\": " + json_str(t.fig4.domain) + ", \"x\": [";
        for (size_t i = 0; i < t.fig4.x_labels.size(); ++i)
            s += (i ? ", " : "") + json_str(t.fig4.x_labels[i]);
        s += "], \"ids\": [";
        for (size_t i = 0; i < t.fig4.ids.size(); ++i)
            s += (i ? ", " : "") + json_str(t.fig4.ids[i]);
        s += "]}";
    }
    return s + "\n}\n";
}

}  // namespace lsf::exp
