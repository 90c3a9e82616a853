// Config loading, overrides, validation and printing (pcdet/config.py, tools/train.py); the
// per-key work is done by the visitors of detectors/config/yaml_visitors.h over schema.h.
#include "detectors/config/config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "detectors/config/yaml_visitors.h"

namespace lsf::det {
namespace cfg {

void config_error(const ReadContext& cx, const YAML::Node& n, const std::string& path, const std::string& msg) {
    const YAML::Mark m = n.Mark();
    std::string where = cx.file;
    if (m.line >= 0 && cx.file != "--set") where += ":" + std::to_string(m.line + 1);
    throw Error("config " + where + ": " + (path.empty() ? "<root>" : path) + ": " + msg);
}

void set_error(const SetRequest& r, const std::string& msg) {
    throw Error("config override --set " + r.key + " " + r.value + ": " + msg);
}

void check_unique_keys(const YAML::Node& n, const std::string& file) {
    if (n.IsSequence()) {
        for (const YAML::Node& c : n) check_unique_keys(c, file);
        return;
    }
    if (!n.IsMap()) return;
    std::vector<std::pair<std::string, int>> seen;  // key, line (1-based)
    for (const auto& kv : n) {
        const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "";
        const int line = kv.first.Mark().line + 1;
        for (const auto& [k, first] : seen)
            if (!key.empty() && k == key)
                throw Error("config " + file + ":" + std::to_string(line) + ": key '" + key +
                            "' given twice in one mapping (first at line " + std::to_string(first) +
                            "); PyYAML would keep the last, yaml-cpp the first: remove one");
        seen.push_back({key, line});
        check_unique_keys(kv.second, file);
    }
}

YAML::Node load_yaml_file(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw Error("config " + path + ": cannot open file");
    std::stringstream ss;
    ss << f.rdbuf();
    try {
        YAML::Node n = YAML::Load(ss.str());
        if (!n.IsMap()) throw Error("config " + path + ": the top level must be a mapping");
        check_unique_keys(n, path);
        return n;
    } catch (const YAML::Exception& ex) {
        throw Error("config " + path + ":" + std::to_string(ex.mark.line + 1) + ":" +
                    std::to_string(ex.mark.column + 1) + ": YAML syntax error: " + ex.msg);
    }
}

std::string resolve_base_path(const ReadContext& cx, const std::string& rel) {
    std::string p = (!rel.empty() && rel[0] == '/') ? rel : cx.data_dir + "/" + rel;
    if (!std::ifstream(p)) throw Error("config " + cx.file + ": _BASE_CONFIG_ '" + rel + "' not found (looked for " + p + ")");
    return p;
}

std::string format_double(double x) {
    char buf[40];
    for (int prec = 1; prec <= 17; ++prec) {
        std::snprintf(buf, sizeof buf, "%.*g", prec, x);
        if (std::strtod(buf, nullptr) == x) break;
    }
    std::string s = buf;
    if (std::isfinite(x) && s.find_first_of(".e") == std::string::npos) s += ".0";
    return s;
}

}  // namespace cfg

namespace {

std::string dir_of(const std::string& path) {
    const size_t slash = path.rfind('/');
    return slash == std::string::npos ? "." : path.substr(0, slash);
}

// The parent of the last "cfgs" component of the path, else the file's folder.
std::string default_data_dir(const std::string& path) {
    const size_t pos = path.rfind("cfgs/");
    if (pos != std::string::npos && (pos == 0 || path[pos - 1] == '/'))
        return pos == 0 ? "." : path.substr(0, pos - 1);
    return dir_of(path);
}

DetectorConfig read_root(const YAML::Node& root, const cfg::ReadContext& cx) {
    DetectorConfig c;
    cfg::read_value(root, c, cx, "");
    return c;
}

}  // namespace

DetectorConfig load_config(const std::string& path, const ConfigLoadOptions& opts) {
    const cfg::ReadContext cx{path, opts.data_dir.empty() ? default_data_dir(path) : opts.data_dir, 0};
    DetectorConfig c = read_root(cfg::load_yaml_file(path), cx);
    c.tag = config_tag(path);
    c.exp_group_path = config_exp_group_path(path);
    c.source_file = path;
    return c;
}

DetectorConfig load_config_string(const std::string& yaml, const std::string& name, const ConfigLoadOptions& opts) {
    const cfg::ReadContext cx{name, opts.data_dir.empty() ? "." : opts.data_dir, 0};
    YAML::Node root;
    try {
        root = YAML::Load(yaml);
    } catch (const YAML::Exception& ex) {
        throw Error("config " + name + ":" + std::to_string(ex.mark.line + 1) + ": YAML syntax error: " + ex.msg);
    }
    if (!root.IsMap()) throw Error("config " + name + ": the top level must be a mapping");
    cfg::check_unique_keys(root, name);
    DetectorConfig c = read_root(root, cx);
    c.tag = config_tag(name);
    c.exp_group_path = config_exp_group_path(name);
    c.source_file = name;
    return c;
}

void apply_override(DetectorConfig& c, const std::string& key, const std::string& value) {
    cfg::SetRequest r;
    r.key = key;
    r.value = value;
    std::string part;
    std::stringstream ss(key);
    while (std::getline(ss, part, '.')) r.parts.push_back(part);
    if (r.parts.empty() || key.back() == '.') cfg::set_error(r, "empty key");
    for (const auto& p : r.parts)
        if (p.empty()) cfg::set_error(r, "empty key component");
    cfg::PathSetter s(r, 0);
    visit(c, s);
    if (!s.found()) cfg::set_error(r, "no top-level key '" + r.parts[0] + "'");
    c.overrides.push_back({key, value});
}

namespace {
// "A.B.0.C" -> {A, B, C}: list indices dropped, so "DATA_PROCESSOR.VOXEL_SIZE" meets
// "DATA_CONFIG.DATA_PROCESSOR.2.VOXEL_SIZE".
std::vector<std::string> key_parts(const std::string& key) {
    std::vector<std::string> out;
    std::string part;
    std::stringstream ss(key);
    while (std::getline(ss, part, '.'))
        if (!part.empty() && part.find_first_not_of("0123456789") != std::string::npos) out.push_back(part);
    return out;
}
// The override set `key` or a part of it (key's parts run inside ov's), or a section holding it.
bool override_touches(const std::string& ov, const std::string& key) {
    const std::vector<std::string> o = key_parts(ov), k = key_parts(key);
    if (k.empty() || o.empty()) return false;
    for (size_t i = 0; i + k.size() <= o.size(); ++i)
        if (std::equal(k.begin(), k.end(), o.begin() + long(i))) return true;
    return o.size() < k.size() && std::equal(o.begin(), o.end(), k.begin());
}
}  // namespace

std::string config_origin(const DetectorConfig& c, const std::string& key) {
    for (auto it = c.overrides.rbegin(); it != c.overrides.rend(); ++it)  // the last one set it
        if (override_touches(it->first, key)) return "config override --set " + it->first + "=" + it->second;
    std::string s = "config " + c.source_file, sets;
    for (const auto& [k, v] : c.overrides) sets += (sets.empty() ? "" : ", ") + k + "=" + v;
    return sets.empty() ? s : s + " (after --set " + sets + ")";
}

void apply_overrides(DetectorConfig& c, const std::vector<std::string>& tokens) {
    for (size_t i = 0; i < tokens.size(); ++i) {
        const std::string& t = tokens[i];
        const size_t eq = t.find('=');
        if (eq != std::string::npos && eq > 0) {
            apply_override(c, t.substr(0, eq), t.substr(eq + 1));
        } else {
            LSF_CHECK(i + 1 < tokens.size(), "--set %s: missing value (use KEY VALUE or KEY=VALUE)", t.c_str());
            apply_override(c, t, tokens[i + 1]);
            ++i;
        }
    }
}

std::string config_to_yaml(const DetectorConfig& c) {
    YAML::Emitter e;
    e.SetIndent(4);
    cfg::write_value(e, c);
    LSF_CHECK(e.good(), "config_to_yaml: %s", e.GetLastError().c_str());
    return std::string(e.c_str()) + "\n";
}

std::string config_tag(const std::string& path) {
    std::string base = path.substr(path.rfind('/') == std::string::npos ? 0 : path.rfind('/') + 1);
    const size_t dot = base.rfind('.');
    return dot == std::string::npos ? base : base.substr(0, dot);
}

std::string config_exp_group_path(const std::string& path) {
    const std::string dir = dir_of(path);
    const size_t pos = (dir + "/").rfind("cfgs/");
    if (pos == std::string::npos || (pos > 0 && dir[pos - 1] != '/')) return "";
    return pos + 5 >= dir.size() ? "" : dir.substr(pos + 5);
}

std::string config_output_dir(const DetectorConfig& c, const std::string& root, const std::string& extra_tag) {
    std::string out = root;
    if (!c.exp_group_path.empty()) out += "/" + c.exp_group_path;
    return out + "/" + (c.tag.empty() ? "config" : c.tag) + "/" + extra_tag;
}

const DataProcessorConfig& voxel_processor(const DetectorConfig& c) {
    for (const auto& p : c.data_config.data_processor)
        if (p.name == "transform_points_to_voxels") return p;
    throw Error("config " + c.source_file + ": DATA_CONFIG.DATA_PROCESSOR has no transform_points_to_voxels");
}

}  // namespace lsf::det
