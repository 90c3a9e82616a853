// eval.json reader (eval_reader.h): find the class object, then classify every numeric leaf below it
// by the words on its path (metric, difficulty, recall set); words it does not know (e.g. the
// "by_range" bins) make it skip the leaf.
#include "apps/experiment/eval_reader.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <vector>

#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf::exp {

namespace {

std::string norm(const std::string& s) {
    std::string o;
    for (char ch : s)
        if (std::isalnum(static_cast<unsigned char>(ch))) o += char(std::tolower(static_cast<unsigned char>(ch)));
    return o;
}

// A path word as (kind, value): kind 'm' metric, 'd' difficulty, 'w' wrapper (ignored), 'r' R11
// (skip), 'x' unknown (skip).
std::pair<char, std::string> classify(const std::string& key) {
    std::string k = norm(key);
    if (k == "r11" || k == "apr11" || k.find("r11") != std::string::npos) return {'r', ""};
    for (const char* strip : {"r40", "ap"}) {
        const size_t at = k.find(strip);
        if (at != std::string::npos && (at == 0 || at + std::string(strip).size() == k.size()))
            k.erase(at, std::string(strip).size());
    }
    if (k.empty() || k == "r40" || k == "ap" || k == "results" || k == "value") return {'w', ""};
    if (k == "bev") return {'m', "bev"};
    if (k == "3d") return {'m', "3d"};
    if (k == "easy" || k == "moderate" || k == "hard" || k == "overall") return {'d', k};
    if (k == "mod") return {'d', "moderate"};
    if (k == "all" || k == "total") return {'d', "overall"};
    return {'x', ""};
}

void collect(const YAML::Node& n, std::vector<std::string>& path, ApValues& out) {
    if (n.IsMap()) {
        for (auto it = n.begin(); it != n.end(); ++it) {
            path.push_back(it->first.as<std::string>());
            collect(it->second, path, out);
            path.pop_back();
        }
        return;
    }
    if (n.IsSequence() && n.size() == 3) {  // [easy, moderate, hard]
        const char* names[3] = {"easy", "moderate", "hard"};
        for (size_t i = 0; i < 3; ++i) {
            path.push_back(names[i]);
            collect(n[i], path, out);
            path.pop_back();
        }
        return;
    }
    if (!n.IsScalar()) return;
    double v = 0;
    if (!parse_double(n.as<std::string>(), &v)) return;
    std::string metric, diff;
    for (const std::string& w : path) {
        const auto [kind, val] = classify(w);
        if (kind == 'r' || kind == 'x') return;
        if (kind == 'm') {
            if (!metric.empty()) return;
            metric = val;
        }
        if (kind == 'd') {
            if (!diff.empty()) return;
            diff = val;
        }
    }
    if (metric.empty()) return;
    if (diff.empty()) diff = "overall";
    out.ap[metric].emplace(diff, v);  // the first one read wins
}

// The class's object: a key equal to cls (case-insensitive) at the top or under wrappers, depth <= 3.
bool find_class(const YAML::Node& n, const std::string& cls, int depth, YAML::Node* out) {
    if (!n.IsMap() || depth > 3) return false;
    for (auto it = n.begin(); it != n.end(); ++it)
        if (norm(it->first.as<std::string>()) == norm(cls)) {
            *out = it->second;
            return true;
        }
    for (auto it = n.begin(); it != n.end(); ++it)
        if (find_class(it->second, cls, depth + 1, out)) return true;
    return false;
}

}  // namespace

double ApValues::get(const std::string& metric, const std::string& difficulty, const std::string& source) const {
    if (not_evaluated) return 0;
    const auto m = ap.find(metric);
    LSF_CHECK(m != ap.end(), "%s: no %s AP", source.c_str(), metric.c_str());
    auto d = m->second.find(difficulty);
    if (d == m->second.end() && (difficulty == "overall" || difficulty == "reported")) d = m->second.find("moderate");
    LSF_CHECK(d != m->second.end(), "%s: no %s AP for difficulty '%s'", source.c_str(), metric.c_str(),
              difficulty.c_str());
    return d->second;
}

ApValues parse_eval_json(const std::string& text, const std::string& cls, const std::string& name) {
    YAML::Node root;
    try {
        root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
        LSF_FAIL("%s:%d: not valid JSON: %s", name.c_str(), e.mark.line + 1, e.msg.c_str());
    }
    LSF_CHECK(root.IsMap(), "%s: eval JSON must be an object", name.c_str());
    YAML::Node c;
    ApValues out;
    if (!find_class(root, cls, 0,
                    &c)) {  // not evaluated: the model detected nothing of the class (devkit rule); its AP is 0
        out.not_evaluated = true;
        return out;
    }
    std::vector<std::string> path;
    collect(c, path, out);
    // The "reported" entry (the value the evaluation protocol quotes): difficulty "reported".
    for (auto it = root.begin(); it != root.end(); ++it) {
        if (norm(it->first.as<std::string>()) != "reported" || !it->second.IsMap()) continue;
        YAML::Node rc;
        if (!find_class(it->second, cls, 3, &rc) || !rc.IsMap()) continue;
        for (auto m = rc.begin(); m != rc.end(); ++m) {
            const auto [kind, metric] = classify(m->first.as<std::string>());
            double v = 0;
            if (kind == 'm' && m->second.IsScalar() && parse_double(m->second.as<std::string>(), &v))
                out.ap[metric]["reported"] = v;
        }
    }
    LSF_CHECK(!out.ap.empty(), "%s: class %s has no BEV or 3D AP entries", name.c_str(), cls.c_str());
    return out;
}

ApValues read_eval_json(const std::string& path, const std::string& cls) {
    return parse_eval_json(read_file_text(path), cls, path);
}

}  // namespace lsf::exp
