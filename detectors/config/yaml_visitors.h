// The visitors that walk detectors/config/schema.h with yaml-cpp (docs/DEVELOPING.md): MapReader reads
// a mapping into a struct (unknown keys, wrong types and a missing NAME are errors naming the file,
// line and key path; `_BASE_CONFIG_` loads a base file first, then the mapping is read over it, so
// mappings merge and scalars and lists replace, as pcdet/config.py merge_new_config), YamlWriter
// emits the effective config, PathSetter applies one `--set KEY.SUB VALUE` override.
// Internal to detectors/config/config.cpp; include config.h instead.
#pragma once
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <optional>
#include <cstdlib>
#include <string>
#include <type_traits>
#include <vector>

#include "lib/core/check.h"

namespace lsf::det::cfg {

struct ReadContext {
    std::string file;        // the file being read ("--set" for overrides)
    std::string data_dir;    // _BASE_CONFIG_ paths resolve against this
    int base_depth = 0;      // how many _BASE_CONFIG_ files deep (limit: a cycle guard)
};

[[noreturn]] void config_error(const ReadContext& cx, const YAML::Node& n, const std::string& path,
                               const std::string& msg);
YAML::Node load_yaml_file(const std::string& path);                            // config.cpp
// Throws naming file and line when a mapping anywhere under n holds a key twice (yaml-cpp keeps
// the first, PyYAML the last: the same file would mean two configs).
void check_unique_keys(const YAML::Node& n, const std::string& file);          // config.cpp
std::string resolve_base_path(const ReadContext& cx, const std::string& rel);  // config.cpp
std::string format_double(double x);  // shortest text that reads back to x

inline std::string join_key(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
}
inline bool is_quoted(const YAML::Node& n) { return n.Tag() == "!"; }

// ---------------- reading ----------------
inline void require_plain_scalar(const YAML::Node& n, const ReadContext& cx, const std::string& path,
                                 const char* what) {
    if (!n.IsScalar()) config_error(cx, n, path, std::string("expected ") + what + ", got a " +
                                                 (n.IsSequence() ? "list" : n.IsMap() ? "mapping" : "null"));
    if (is_quoted(n)) config_error(cx, n, path, std::string("expected ") + what + ", got the string '" +
                                                n.Scalar() + "'");
}
inline void read_value(const YAML::Node& n, bool& out, const ReadContext& cx, const std::string& path) {
    require_plain_scalar(n, cx, path, "True or False");
    const std::string& s = n.Scalar();
    if (s == "True" || s == "true" || s == "TRUE") out = true;
    else if (s == "False" || s == "false" || s == "FALSE") out = false;
    else config_error(cx, n, path, "expected True or False, got '" + s + "'");
}
inline void read_value(const YAML::Node& n, int& out, const ReadContext& cx, const std::string& path) {
    require_plain_scalar(n, cx, path, "an integer");
    try {
        out = n.as<int>();
    } catch (const YAML::Exception&) {
        config_error(cx, n, path, "expected an integer, got '" + n.Scalar() + "'");
    }
}
inline void read_value(const YAML::Node& n, double& out, const ReadContext& cx, const std::string& path) {
    require_plain_scalar(n, cx, path, "a number");
    try {
        out = n.as<double>();
    } catch (const YAML::Exception&) {
        config_error(cx, n, path, "expected a number, got '" + n.Scalar() + "'");
    }
}
inline void read_value(const YAML::Node& n, std::string& out, const ReadContext& cx, const std::string& path) {
    if (!n.IsScalar()) config_error(cx, n, path, "expected a string");
    out = n.Scalar();
}
template <class T> void read_value(const YAML::Node& n, std::vector<T>& out, const ReadContext& cx,
                                   const std::string& path) {
    if (!n.IsSequence()) config_error(cx, n, path, "expected a list");
    std::vector<T> items(n.size());  // lists replace: every element starts from its defaults
    for (size_t i = 0; i < n.size(); ++i) read_value(n[i], items[i], cx, path + "." + std::to_string(i));
    out = std::move(items);
}
template <class T> void read_value(const YAML::Node& n, std::optional<T>& out, const ReadContext& cx,
                                   const std::string& path) {
    if (!out) out.emplace();
    read_value(n, *out, cx, path);
}

template <class T> void read_struct(const YAML::Node& n, T& out, const ReadContext& cx, const std::string& path);

// A mapping read into a struct: any sub-mapping may name a `_BASE_CONFIG_` to read first.
template <class T> void read_value(const YAML::Node& n, T& out, const ReadContext& cx, const std::string& path) {
    if (!n.IsMap()) config_error(cx, n, path, "expected a mapping");
    if (const YAML::Node base = n["_BASE_CONFIG_"]) {
        // Unlike OpenPCDet, a base may name its own base (so data/cfgs/kitti/second.yaml can be
        // `_BASE_CONFIG_: cfgs/kitti_models/second.yaml`); the depth limit stops cycles.
        if (cx.base_depth >= 8) config_error(cx, base, path, "_BASE_CONFIG_ nested deeper than 8 (a cycle?)");
        if (!base.IsScalar()) config_error(cx, base, path, "_BASE_CONFIG_ must be a path");
        ReadContext bcx{resolve_base_path(cx, base.Scalar()), cx.data_dir, cx.base_depth + 1};
        read_value(load_yaml_file(bcx.file), out, bcx, path);  // the base may name its own base
    }
    read_struct(n, out, cx, path);
}

class MapReader {
public:
    MapReader(const YAML::Node& node, const ReadContext& cx, std::string path)
        : node_(node), cx_(cx), path_(std::move(path)) {}

    template <class T> void operator()(const char* key, T& field) {
        seen_.push_back(key);
        const YAML::Node child = node_[key];
        if (child) read_value(child, field, cx_, join_key(path_, key));
    }
    [[noreturn]] void invalid(const std::string& msg) { config_error(cx_, node_, path_, msg); }

    void finish() const {  // every key in the mapping must be a schema key
        for (const auto& kv : node_) {
            const std::string key = kv.first.Scalar();
            if (key == "_BASE_CONFIG_" || std::find(seen_.begin(), seen_.end(), key) != seen_.end()) continue;
            std::string known;
            for (const auto& s : seen_) known += (known.empty() ? "" : ", ") + s;
            config_error(cx_, kv.first, join_key(path_, key), "unknown key (known here: " + known + ")");
        }
    }

private:
    const YAML::Node& node_;
    const ReadContext& cx_;
    std::string path_;
    std::vector<std::string> seen_;
};

template <class T> void read_struct(const YAML::Node& n, T& out, const ReadContext& cx, const std::string& path) {
    MapReader r(n, cx, path);
    visit(out, r);
    r.finish();
}

// ---------------- writing (the effective config, OpenPCDet style) ----------------
inline void write_value(YAML::Emitter& e, const bool& b) { e << (b ? "True" : "False"); }
inline void write_value(YAML::Emitter& e, const int& x) { e << x; }
inline void write_value(YAML::Emitter& e, const double& x) { e << format_double(x); }
inline void write_value(YAML::Emitter& e, const std::string& s) {
    if (s.empty()) e << YAML::SingleQuoted << s;
    else e << s;
}
template <class T> void write_value(YAML::Emitter& e, const std::vector<T>& v);
template <class T> void write_value(YAML::Emitter& e, const T& s);

class YamlWriter {
public:
    explicit YamlWriter(YAML::Emitter& e) : e_(e) {}
    template <class T> void operator()(const char* key, T& field) {
        e_ << YAML::Key << key << YAML::Value;
        write_value(e_, field);
    }
    template <class T> void operator()(const char* key, std::optional<T>& field) {
        if (field) (*this)(key, *field);
    }
    [[noreturn]] void invalid(const std::string& msg) { LSF_FAIL("cannot write config: %s", msg.c_str()); }

private:
    YAML::Emitter& e_;
};

template <class T> void write_value(YAML::Emitter& e, const std::vector<T>& v) {
    constexpr bool scalar = std::is_arithmetic<T>::value || std::is_same<T, std::string>::value;
    constexpr bool nested_numbers = std::is_same<T, std::vector<double>>::value;
    if (scalar || nested_numbers) e << YAML::Flow;
    e << YAML::BeginSeq;
    for (const T& x : v) write_value(e, x);
    e << YAML::EndSeq;
}
template <class T> void write_value(YAML::Emitter& e, const T& s) {
    T copy = s;  // visit() takes non-const references
    YamlWriter w(e);
    e << YAML::BeginMap;
    visit(copy, w);
    e << YAML::EndMap;
}

// ---------------- --set KEY.SUB VALUE ----------------
struct SetRequest {
    std::vector<std::string> parts;  // "MODEL.DENSE_HEAD.NUM_DIR_BINS" split at '.'
    std::string key, value;          // as given
};
[[noreturn]] void set_error(const SetRequest& r, const std::string& msg);

inline YAML::Node parse_set_value(const SetRequest& r, const std::string& text) {
    try {
        return YAML::Load(text);
    } catch (const YAML::Exception& ex) {
        set_error(r, "cannot parse '" + text + "': " + ex.msg);
    }
}
inline void assign_text(const SetRequest& r, std::string& f) { f = r.value; }
// "k:v,k2:v2" -> "{k: v, k2: v2}" (commas inside brackets are kept).
inline std::string mapping_text(const std::string& v) {
    if (!v.empty() && v[0] == '{') return v;
    std::string out = "{", piece;
    int depth = 0;
    auto flush = [&] {
        const size_t colon = piece.find(':');
        out += (out.size() > 1 ? ", " : "") +
               (colon == std::string::npos ? piece : piece.substr(0, colon) + ": " + piece.substr(colon + 1));
        piece.clear();
    };
    for (char ch : v) {
        depth += (ch == '[' || ch == '{') - (ch == ']' || ch == '}');
        if (ch == ',' && depth == 0) flush();
        else piece += ch;
    }
    if (!piece.empty()) flush();
    return out + "}";
}
template <class T> void assign_text(const SetRequest& r, T& f) {  // bool, int, double or a mapping
    const std::string text = std::is_arithmetic<T>::value ? r.value : mapping_text(r.value);
    read_value(parse_set_value(r, text), f, ReadContext{"--set", "", 8}, r.key);
}
template <class T> void assign_text(const SetRequest& r, std::vector<T>& f) {  // "a,b,c" or "[a, b, c]"
    const std::string& v = r.value;
    const std::string text = (!v.empty() && v[0] == '[') ? v : "[" + v + "]";
    read_value(parse_set_value(r, text), f, ReadContext{"--set", "", 8}, r.key);
}
template <class T> void assign_text(const SetRequest& r, std::optional<T>& f) {
    if (!f) set_error(r, "this section is not present in the config");
    assign_text(r, *f);
}

template <class T> void set_at(const SetRequest& r, size_t next, T& field);

class PathSetter {
public:
    PathSetter(const SetRequest& r, size_t depth) : r_(r), depth_(depth) {}
    template <class T> void operator()(const char* key, T& field) {
        if (found_ || r_.parts[depth_] != key) return;
        found_ = true;
        set_at(r_, depth_ + 1, field);
    }
    [[noreturn]] void invalid(const std::string& msg) { set_error(r_, msg); }
    bool found() const { return found_; }

private:
    const SetRequest& r_;
    size_t depth_;
    bool found_ = false;
};

inline void descend(const SetRequest& r, size_t next, std::string&) { set_error(r, "'" + r.parts[next - 1] + "' is a value, not a section"); }
inline void descend(const SetRequest& r, size_t next, bool&) { set_error(r, "'" + r.parts[next - 1] + "' is a value, not a section"); }
inline void descend(const SetRequest& r, size_t next, int&) { set_error(r, "'" + r.parts[next - 1] + "' is a value, not a section"); }
inline void descend(const SetRequest& r, size_t next, double&) { set_error(r, "'" + r.parts[next - 1] + "' is a value, not a section"); }
template <class T> void descend(const SetRequest& r, size_t next, std::vector<T>& f) {
    const std::string& idx = r.parts[next];
    char* end = nullptr;
    const long i = std::strtol(idx.c_str(), &end, 10);
    if (idx.empty() || *end != '\0' || i < 0 || size_t(i) >= f.size())
        set_error(r, "'" + idx + "' is not an index of a list of " + std::to_string(f.size()));
    set_at(r, next + 1, f[size_t(i)]);
}
template <class T> void descend(const SetRequest& r, size_t next, std::optional<T>& f) {
    if (!f) set_error(r, "section '" + r.parts[next - 1] + "' is not present in the config");
    descend(r, next, *f);
}
template <class T> void descend(const SetRequest& r, size_t next, T& f) {  // a struct
    PathSetter s(r, next);
    visit(f, s);
    if (!s.found()) set_error(r, "no key '" + r.parts[next] + "' under '" + r.parts[next - 1] + "'");
}

template <class T> void set_at(const SetRequest& r, size_t next, T& field) {
    if (next == r.parts.size()) assign_text(r, field);
    else descend(r, next, field);
}

}  // namespace lsf::det::cfg
