// Plan reader (plan.h), with yaml-cpp: strict keys, references checked, configs loaded at plan load so
// a missing or broken config is an error before anything runs.
#include "apps/experiment/plan.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <functional>
#include <regex>
#include <set>

#include "detectors/config/config.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace fs = std::filesystem;

namespace lsf::exp {

namespace {

struct Ctx {
    std::string file, base_dir;
    std::string at(const YAML::Node& n) const { return strprintf("%s:%d", file.c_str(), n.Mark().line + 1); }
};

void check_keys(const Ctx& c, const YAML::Node& map, const std::string& where, const std::set<std::string>& keys) {
    LSF_CHECK(map.IsMap(), "%s: '%s' must be a mapping", c.at(map).c_str(), where.c_str());
    for (auto it = map.begin(); it != map.end(); ++it) {
        const std::string k = it->first.as<std::string>();
        if (keys.count(k)) continue;
        std::string known;
        for (const std::string& s : keys)
            known += (known.empty() ? "" : ", ") + s;
        LSF_FAIL("%s: unknown key '%s' in %s (known: %s)", c.at(it->first).c_str(), k.c_str(), where.c_str(),
                 known.c_str());
    }
}

template <class T>
T get(const Ctx& c, const YAML::Node& n, const std::string& key, const char* what) {
    try {
        return n.as<T>();
    } catch (const YAML::Exception&) {
        LSF_FAIL("%s: '%s' must be %s", c.at(n).c_str(), key.c_str(), what);
    }
}

std::string str(const Ctx& c, const YAML::Node& n, const std::string& key) {
    LSF_CHECK(n.IsScalar(), "%s: '%s' must be a string", c.at(n).c_str(), key.c_str());
    return n.as<std::string>();
}

std::vector<std::string> str_list(const Ctx& c, const YAML::Node& n, const std::string& key) {
    LSF_CHECK(n.IsSequence(), "%s: '%s' must be a list", c.at(n).c_str(), key.c_str());
    std::vector<std::string> v;
    for (const YAML::Node& e : n)
        v.push_back(str(c, e, key));
    return v;
}

// `--set` tokens, each KEY=VALUE (passed on as one argument; the keys are not interpreted here).
std::vector<std::string> set_list(const Ctx& c, const YAML::Node& n, const std::string& key) {
    std::vector<std::string> v = str_list(c, n, key);
    for (const std::string& t : v)
        LSF_CHECK(t.find('=') != std::string::npos && t.find('=') > 0,
                  "%s: %s entry '%s' must be KEY=VALUE (e.g. DATA_CONFIG.FOV_POINTS_ONLY=True)", c.at(n).c_str(),
                  key.c_str(), t.c_str());
    return v;
}

// A path as written, next to the plan, or under the repository's data/ folder (with `prefix`, e.g.
// "sensors/" for profile names, and `suffix` ".yaml").
std::string resolve(const Ctx& c, const YAML::Node& n, const std::string& key, const std::string& prefix,
                    const std::string& suffix, bool dir) {
    const std::string p = str(c, n, key);
    std::vector<std::string> tries;
    if (fs::path(p).is_absolute())
        tries = {p};
    else {
        tries = {c.base_dir + "/" + p, std::string(LSF_SOURCE_DIR) + "/data/" + p};
        if (!prefix.empty() || !suffix.empty())
            tries.push_back(std::string(LSF_SOURCE_DIR) + "/data/" + prefix + p + suffix);
    }
    for (const std::string& t : tries)
        if (dir ? fs::is_directory(t) : fs::is_regular_file(t)) return fs::path(t).lexically_normal().string();
    std::string looked;
    for (const std::string& t : tries)
        looked += (looked.empty() ? "" : ", ") + t;
    LSF_FAIL("%s: %s '%s' not found (looked for %s)", c.at(n).c_str(), key.c_str(), p.c_str(), looked.c_str());
}

bool valid_name(const std::string& s) {
    return std::regex_match(s, std::regex("[A-Za-z0-9][A-Za-z0-9_.-]*"));
}

Variant parse_variant(const Ctx& c, const YAML::Node& n) {
    const std::string s = str(c, n, "VARIANTS");
    std::smatch m;
    LSF_CHECK(std::regex_match(s, m, std::regex("([0-9]+)([\\^*]?)")),
              "%s: VARIANTS entry '%s' must be a beam count with an optional ^ (every 2nd point per beam): "
              "32, 32^, 16, 16^",
              c.at(n).c_str(), s.c_str());
    Variant v;
    v.beams = std::stoi(m[1].str());
    v.halve = !m[2].str().empty();
    v.label = m[1].str() + (v.halve ? "^" : "");
    LSF_CHECK(v.beams >= 1 && v.beams <= 128, "%s: VARIANTS entry '%s': beams must be 1..128", c.at(n).c_str(),
              s.c_str());
    return v;
}

Domain parse_domain(const Ctx& c, const std::string& name, const YAML::Node& n) {
    const std::string where = "DOMAINS." + name;
    check_keys(c, n, where,
               {"LABEL", "PROFILE", "FRAMES", "VAL_FRAMES", "SEED", "ROOT", "SPLIT", "TRAIN_SET", "EVAL_SET",
                "DIFFICULTY", "BEAMS", "VARIANTS"});
    LSF_CHECK(valid_name(name), "%s: domain name '%s' must be letters, digits, '_', '-', '.'", c.at(n).c_str(),
              name.c_str());
    Domain d;
    d.name = name;
    d.label = n["LABEL"] ? str(c, n["LABEL"], where + ".LABEL") : name;
    LSF_CHECK(bool(n["PROFILE"]) != bool(n["ROOT"]),
              "%s: %s needs exactly one of PROFILE (simulated) and ROOT "
              "(an existing KITTI-format dataset)",
              c.at(n).c_str(), where.c_str());
    if (n["PROFILE"]) {
        d.profile = resolve(c, n["PROFILE"], where + ".PROFILE", "sensors/", ".yaml", false);
        for (const char* k : {"FRAMES", "VAL_FRAMES", "SEED"})
            LSF_CHECK(n[k], "%s: simulated domain %s needs %s", c.at(n).c_str(), name.c_str(), k);
        d.frames = get<int64_t>(c, n["FRAMES"], where + ".FRAMES", "an integer");
        d.val_frames = get<int64_t>(c, n["VAL_FRAMES"], where + ".VAL_FRAMES", "an integer");
        d.sim_seed = get<uint64_t>(c, n["SEED"], where + ".SEED", "a non-negative integer");
        LSF_CHECK(d.frames >= 0 && d.val_frames >= 1 && d.frames + d.val_frames <= 1000000,
                  "%s: %s: need FRAMES >= 0, VAL_FRAMES >= 1, FRAMES + VAL_FRAMES <= 1000000", c.at(n).c_str(),
                  where.c_str());
    } else {
        for (const char* k : {"FRAMES", "VAL_FRAMES", "SEED"})
            LSF_CHECK(!n[k], "%s: %s: %s is for simulated domains (PROFILE), not ROOT", c.at(n[k]).c_str(),
                      where.c_str(), k);
        d.root = resolve(c, n["ROOT"], where + ".ROOT", "", "", true);
    }
    if (n["SPLIT"]) d.split = str(c, n["SPLIT"], where + ".SPLIT");
    if (n["TRAIN_SET"]) d.train_set = set_list(c, n["TRAIN_SET"], where + ".TRAIN_SET");
    if (n["EVAL_SET"]) d.eval_set = set_list(c, n["EVAL_SET"], where + ".EVAL_SET");
    if (n["DIFFICULTY"]) d.difficulty = str(c, n["DIFFICULTY"], where + ".DIFFICULTY");
    LSF_CHECK(d.difficulty == "easy" || d.difficulty == "moderate" || d.difficulty == "hard" ||
                  d.difficulty == "overall" || d.difficulty == "reported",
              "%s: %s.DIFFICULTY must be easy, moderate, hard, overall or reported, got '%s'",
              c.at(n["DIFFICULTY"]).c_str(), where.c_str(), d.difficulty.c_str());
    if (n["BEAMS"]) d.beams_label = str(c, n["BEAMS"], where + ".BEAMS");
    if (n["VARIANTS"]) {
        LSF_CHECK(n["VARIANTS"].IsSequence(), "%s: %s.VARIANTS must be a list", c.at(n["VARIANTS"]).c_str(),
                  where.c_str());
        for (const YAML::Node& v : n["VARIANTS"])
            d.variants.push_back(parse_variant(c, v));
    }
    return d;
}

// "stage", "row" or "row.stage".
StageRef parse_ref(const std::string& text) {
    StageRef r;
    const size_t dot = text.find('.');
    r.row = dot == std::string::npos ? text : text.substr(0, dot);
    r.stage = dot == std::string::npos ? "" : text.substr(dot + 1);
    return r;
}

Stage parse_stage(const Ctx& c, const std::string& where, const YAML::Node& n) {
    check_keys(c, n, where, {"NAME", "CFG", "EPOCHS", "SET", "PRETRAINED", "TEACHER", "TARGET_DATA"});
    Stage s;
    LSF_CHECK(n["NAME"] && n["CFG"], "%s: %s needs NAME and CFG", c.at(n).c_str(), where.c_str());
    s.name = str(c, n["NAME"], where + ".NAME");
    LSF_CHECK(valid_name(s.name) && s.name.find('.') == std::string::npos,
              "%s: stage name '%s' must be letters, digits, '_', '-'", c.at(n["NAME"]).c_str(), s.name.c_str());
    s.cfg = resolve(c, n["CFG"], where + ".CFG", "", "", false);
    if (n["EPOCHS"]) {
        s.epochs = get<int>(c, n["EPOCHS"], where + ".EPOCHS", "an integer");
        LSF_CHECK(s.epochs >= 1, "%s: %s.EPOCHS must be >= 1", c.at(n["EPOCHS"]).c_str(), where.c_str());
    }
    if (n["SET"]) s.set = set_list(c, n["SET"], where + ".SET");
    if (n["PRETRAINED"]) s.pretrained = parse_ref(str(c, n["PRETRAINED"], where + ".PRETRAINED"));
    if (n["TEACHER"]) s.teacher = parse_ref(str(c, n["TEACHER"], where + ".TEACHER"));
    if (n["TARGET_DATA"]) s.target_data = str(c, n["TARGET_DATA"], where + ".TARGET_DATA");
    return s;
}

// Resolves a stage reference against the row itself (earlier stages) and then the other rows.
void resolve_ref(const Ctx& c, const YAML::Node& at, const Plan& p, const Row& row, size_t stage_index, StageRef& ref,
                 const char* key) {
    if (ref.empty()) return;
    const std::string text = ref.stage.empty() ? ref.row : ref.row + "." + ref.stage;
    if (ref.stage.empty())
        for (size_t i = 0; i < stage_index; ++i)
            if (row.stages[i].name == ref.row) {
                ref = {row.name, ref.row};
                return;
            }
    for (const Row& r : p.rows) {
        if (r.name != ref.row) continue;
        LSF_CHECK(r.name != row.name || ref.stage.empty() == false, "%s: %s '%s' names its own row", c.at(at).c_str(),
                  key, text.c_str());
        if (ref.stage.empty()) ref.stage = r.stages.back().name;
        for (size_t i = 0; i < r.stages.size(); ++i)
            if (r.stages[i].name == ref.stage) {
                LSF_CHECK(r.name != row.name || i < stage_index, "%s: %s '%s' is not an earlier stage",
                          c.at(at).c_str(), key, text.c_str());
                return;
            }
        LSF_FAIL("%s: %s '%s': row %s has no stage '%s'", c.at(at).c_str(), key, text.c_str(), r.name.c_str(),
                 ref.stage.c_str());
    }
    LSF_FAIL("%s: %s '%s' is neither an earlier stage of row %s nor a row", c.at(at).c_str(), key, text.c_str(),
             row.name.c_str());
}

// Rows ordered so that every row a stage references comes first; a cycle is an error.
std::vector<Row> order_rows(const Ctx& c, const std::vector<Row>& rows) {
    std::vector<Row> out;
    std::map<std::string, int> state;  // 0 new, 1 visiting, 2 done
    std::function<void(const Row&)> visit = [&](const Row& r) {
        LSF_CHECK(state[r.name] != 1, "%s: MODELS: rows reference each other in a cycle (through %s)", c.file.c_str(),
                  r.name.c_str());
        if (state[r.name] == 2) return;
        state[r.name] = 1;
        for (const Stage& s : r.stages)
            for (const StageRef* ref : {&s.pretrained, &s.teacher})
                if (!ref->empty() && ref->row != r.name)
                    for (const Row& o : rows)
                        if (o.name == ref->row) visit(o);
        state[r.name] = 2;
        out.push_back(r);
    };
    for (const Row& r : rows)
        visit(r);
    return out;
}

// Epochs from the config (with the domain's and the stage's --set) when the plan gives none; loading
// the config here makes a missing key or file an error before anything runs.
void resolve_epochs(const Ctx& c, const YAML::Node& at, const Plan& p, const Row& r, Stage& s) {
    det::DetectorConfig cfg = det::load_config(s.cfg);
    std::vector<std::string> tokens = p.domain(r.train_domain).train_set;
    tokens.insert(tokens.end(), s.set.begin(), s.set.end());
    auto apply = [&](const std::vector<std::string>& t) {
        try {
            det::apply_overrides(cfg, t);
        } catch (const Error& e) {
            LSF_FAIL("%s: row %s stage %s: %s", c.at(at).c_str(), r.name.c_str(), s.name.c_str(), e.what());
        }
    };
    apply(tokens);
    LSF_CHECK(s.target_data.empty() || cfg.self_train, "%s: row %s stage %s: TARGET_DATA needs a self-training config "
              "(SELF_TRAIN and DATA_CONFIG_TAR; %s has none)", c.at(at).c_str(), r.name.c_str(), s.name.c_str(),
              s.cfg.c_str());
    LSF_CHECK(!s.target_data.empty() || !cfg.self_train, "%s: row %s stage %s: the self-training config %s needs "
              "TARGET_DATA (the unlabelled target domain)", c.at(at).c_str(), r.name.c_str(), s.name.c_str(),
              s.cfg.c_str());
    if (!s.target_data.empty()) {  // the scheduler's tokens, with the folder it will use
        apply(target_data_set(p.domain(s.target_data), "DIR/data/" + s.target_data));
        try {
            det::validate_config(cfg);
        } catch (const Error& e) {
            LSF_FAIL("%s: row %s stage %s: %s", c.at(at).c_str(), r.name.c_str(), s.name.c_str(), e.what());
        }
    }
    if (s.epochs == 0) s.epochs = cfg.optimization.num_epochs;
}

Row parse_row(const Ctx& c, const std::string& where, const YAML::Node& n) {
    check_keys(c, n, where, {"NAME", "LABEL", "ORACLE", "STAGES"});
    Row r;
    LSF_CHECK(n["NAME"] && n["STAGES"], "%s: %s needs NAME and STAGES", c.at(n).c_str(), where.c_str());
    r.name = str(c, n["NAME"], where + ".NAME");
    LSF_CHECK(valid_name(r.name) && r.name.find('.') == std::string::npos,
              "%s: row name '%s' must be letters, digits, '_', '-'", c.at(n["NAME"]).c_str(), r.name.c_str());
    r.label = n["LABEL"] ? str(c, n["LABEL"], where + ".LABEL") : r.name;
    if (n["ORACLE"]) r.oracle = str(c, n["ORACLE"], where + ".ORACLE");
    const YAML::Node st = n["STAGES"];
    LSF_CHECK(st.IsSequence() && st.size() > 0, "%s: %s.STAGES must be a non-empty list", c.at(st).c_str(),
              where.c_str());
    for (size_t i = 0; i < st.size(); ++i) {
        r.stages.push_back(parse_stage(c, strprintf("%s.STAGES[%zu]", where.c_str(), i), st[i]));
        for (size_t j = 0; j < i; ++j)
            LSF_CHECK(r.stages[j].name != r.stages[i].name, "%s: row %s: stage name '%s' used twice",
                      c.at(st[i]).c_str(), r.name.c_str(), r.stages[i].name.c_str());
    }
    return r;
}

}  // namespace

const Domain& Plan::domain(const std::string& n) const {
    for (const Domain& d : domains)
        if (d.name == n) return d;
    LSF_FAIL("%s: no domain '%s'", file.c_str(), n.c_str());
}

const Row& Plan::row(const std::string& n) const {
    for (const Row& r : rows)
        if (r.name == n) return r;
    LSF_FAIL("%s: no row '%s'", file.c_str(), n.c_str());
}

std::vector<std::string> target_data_set(const Domain& d, const std::string& root) {
    std::vector<std::string> t{"DATA_CONFIG_TAR.DATA_PATH=" + root};
    const std::string pre = "DATA_CONFIG.";
    for (const std::string& e : d.eval_set)
        if (e.rfind(pre, 0) == 0) t.push_back("DATA_CONFIG_TAR." + e.substr(pre.size()));
    return t;
}

std::string variant_id(const Domain& d, const Variant& v) {
    return d.name + "@" + std::to_string(v.beams) + (v.halve ? "h" : "");
}

std::vector<std::string> Plan::eval_domains(const Row& r) const {
    std::vector<std::string> names;
    if (!r.oracle.empty())
        names = {r.oracle};
    else {
        if (eval_source) names.push_back(source);
        for (const std::string& t : targets)
            if (t != source || !eval_source) names.push_back(t);
    }
    std::vector<std::string> ids;
    for (const std::string& n : names) {
        ids.push_back(n);
        for (const Variant& v : domain(n).variants)
            ids.push_back(variant_id(domain(n), v));
    }
    return ids;
}

Plan load_plan_string(const std::string& yaml, const std::string& name, const std::string& base_dir) {
    Ctx c{name, base_dir};
    YAML::Node root;
    try {
        root = YAML::Load(yaml);
    } catch (const YAML::Exception& e) {
        LSF_FAIL("%s:%d: YAML error: %s", name.c_str(), e.mark.line + 1, e.msg.c_str());
    }
    check_keys(c, root, "the plan",
               {"NAME", "DESCRIPTION", "CLASS", "SEEDS", "SEED_BASE", "DOMAINS", "SOURCE", "TARGETS", "EVAL_SOURCE",
                "BASELINE", "MODELS"});
    for (const char* k : {"DOMAINS", "SOURCE", "TARGETS", "MODELS"})
        LSF_CHECK(root[k], "%s: the plan needs %s", name.c_str(), k);
    Plan p;
    p.file = name;
    p.name = root["NAME"] ? str(c, root["NAME"], "NAME") : fs::path(name).stem().string();
    if (root["DESCRIPTION"]) p.description = str(c, root["DESCRIPTION"], "DESCRIPTION");
    if (root["CLASS"]) p.cls = str(c, root["CLASS"], "CLASS");
    if (root["SEEDS"]) p.seeds = get<int>(c, root["SEEDS"], "SEEDS", "an integer");
    LSF_CHECK(p.seeds >= 1 && p.seeds <= 100, "%s: SEEDS must be 1..100", c.at(root).c_str());
    if (root["SEED_BASE"]) p.seed_base = get<uint64_t>(c, root["SEED_BASE"], "SEED_BASE", "a non-negative integer");
    if (root["EVAL_SOURCE"]) p.eval_source = get<bool>(c, root["EVAL_SOURCE"], "EVAL_SOURCE", "true or false");

    const YAML::Node doms = root["DOMAINS"];
    LSF_CHECK(doms.IsMap() && doms.size() > 0, "%s: DOMAINS must be a non-empty mapping", c.at(doms).c_str());
    for (auto it = doms.begin(); it != doms.end(); ++it)
        p.domains.push_back(parse_domain(c, it->first.as<std::string>(), it->second));
    auto known_domain = [&](const YAML::Node& at, const std::string& d, const char* key) {
        for (const Domain& x : p.domains)
            if (x.name == d) return;
        LSF_FAIL("%s: %s: no domain '%s' in DOMAINS", c.at(at).c_str(), key, d.c_str());
    };
    p.source = str(c, root["SOURCE"], "SOURCE");
    known_domain(root["SOURCE"], p.source, "SOURCE");
    p.targets = str_list(c, root["TARGETS"], "TARGETS");
    LSF_CHECK(!p.targets.empty(), "%s: TARGETS must name at least one domain", c.at(root["TARGETS"]).c_str());
    for (const std::string& t : p.targets)
        known_domain(root["TARGETS"], t, "TARGETS");

    const YAML::Node models = root["MODELS"];
    LSF_CHECK(models.IsSequence() && models.size() > 0, "%s: MODELS must be a non-empty list", c.at(models).c_str());
    std::vector<Row> rows;
    for (size_t i = 0; i < models.size(); ++i) {
        Row r = parse_row(c, strprintf("MODELS[%zu]", i), models[i]);
        for (const Row& o : rows)
            LSF_CHECK(o.name != r.name, "%s: row name '%s' used twice", c.at(models[i]).c_str(), r.name.c_str());
        if (!r.oracle.empty()) known_domain(models[i]["ORACLE"], r.oracle, "ORACLE");
        r.train_domain = r.oracle.empty() ? p.source : r.oracle;
        rows.push_back(r);
    }
    p.rows = rows;  // references resolve against the rows as written
    for (size_t i = 0; i < models.size(); ++i)
        for (size_t s = 0; s < rows[i].stages.size(); ++s) {
            const YAML::Node sn = models[i]["STAGES"][s];
            resolve_ref(c, sn["PRETRAINED"] ? sn["PRETRAINED"] : sn, p, rows[i], s, rows[i].stages[s].pretrained,
                        "PRETRAINED");
            resolve_ref(c, sn["TEACHER"] ? sn["TEACHER"] : sn, p, rows[i], s, rows[i].stages[s].teacher, "TEACHER");
        }
    for (const Row& r : rows) {
        const Domain& d = p.domain(r.train_domain);
        LSF_CHECK(!d.simulated() || d.frames > 0,
                  "%s: row %s trains on domain %s, which has FRAMES: 0 (no training "
                  "frames)",
                  name.c_str(), r.name.c_str(), d.name.c_str());
    }
    for (size_t i = 0; i < models.size(); ++i)
        for (size_t s = 0; s < rows[i].stages.size(); ++s) {
            const std::string& t = rows[i].stages[s].target_data;
            if (t.empty()) continue;
            const YAML::Node at = models[i]["STAGES"][s]["TARGET_DATA"];
            known_domain(at, t, "TARGET_DATA");
            const Domain& d = p.domain(t);
            LSF_CHECK(!d.simulated() || d.frames > 0, "%s: TARGET_DATA: domain %s has FRAMES: 0 (self-training reads "
                      "its training frames)", c.at(at).c_str(), t.c_str());
            LSF_CHECK(t != rows[i].train_domain, "%s: TARGET_DATA: %s is the domain row %s trains on",
                      c.at(at).c_str(), t.c_str(), rows[i].name.c_str());
        }
    std::map<std::string, const YAML::Node> stage_nodes;  // "row/stage" -> its plan node (errors)
    for (size_t i = 0; i < models.size(); ++i)
        for (size_t s = 0; s < rows[i].stages.size(); ++s)
            stage_nodes.emplace(rows[i].name + "/" + rows[i].stages[s].name, models[i]["STAGES"][s]);
    p.rows = order_rows(c, rows);
    for (Row& r : p.rows)
        for (Stage& s : r.stages)
            resolve_epochs(c, stage_nodes.at(r.name + "/" + s.name), p, r, s);
    p.baseline = root["BASELINE"] ? str(c, root["BASELINE"], "BASELINE") : rows.front().name;
    bool found = false;
    for (const Row& r : rows)
        found |= r.name == p.baseline && r.oracle.empty();
    LSF_CHECK(found, "%s: BASELINE '%s' is not a (non-Oracle) row", name.c_str(), p.baseline.c_str());
    return p;
}

Plan load_plan(const std::string& path) {
    LSF_CHECK(file_exists(path), "experiment: plan %s not found", path.c_str());
    const std::string dir = fs::path(path).parent_path().string();
    return load_plan_string(read_file_text(path), path, dir.empty() ? "." : dir);
}

}  // namespace lsf::exp
