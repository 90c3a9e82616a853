// YAML reader and writer of simulation profiles (sensor_profile_yaml.h), with yaml-cpp.
#include "apps/sensor_profile_yaml.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <set>
#include <type_traits>

#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf::app {

namespace {

using sim::ClassSpec;
using sim::SimProfile;

struct Ctx {
    std::string name;
    std::string at(const YAML::Node& n) const { return strprintf("%s:%d", name.c_str(), n.Mark().line + 1); }
};

void check_keys(const Ctx& c, const YAML::Node& map, const std::string& where, const std::set<std::string>& keys) {
    LSF_CHECK(map.IsMap(), "%s: '%s' must be a mapping", c.at(map).c_str(), where.c_str());
    for (auto it = map.begin(); it != map.end(); ++it) {
        std::string k = it->first.as<std::string>();
        if (!keys.count(k)) {
            std::string known;
            for (const std::string& s : keys) known += (known.empty() ? "" : ", ") + s;
            LSF_FAIL("%s: unknown key '%s' in '%s' (known: %s)", c.at(it->first).c_str(), k.c_str(), where.c_str(),
                     known.c_str());
        }
    }
}

double get_number(const Ctx& c, const YAML::Node& n, const std::string& key) {
    try {
        return n.as<double>();
    } catch (const YAML::Exception&) {
        LSF_FAIL("%s: '%s' must be a number", c.at(n).c_str(), key.c_str());
    }
}

int get_int(const Ctx& c, const YAML::Node& n, const std::string& key) {
    try {
        return n.as<int>();
    } catch (const YAML::Exception&) {
        LSF_FAIL("%s: '%s' must be an integer", c.at(n).c_str(), key.c_str());
    }
}

template <class T>
std::array<T, 2> get_pair(const Ctx& c, const YAML::Node& n, const std::string& key) {
    LSF_CHECK(n.IsSequence() && n.size() == 2, "%s: '%s' must be a list of two values [a, b]", c.at(n).c_str(),
              key.c_str());
    if constexpr (std::is_same_v<T, int>)
        return {get_int(c, n[0], key), get_int(c, n[1], key)};
    else
        return {get_number(c, n[0], key), get_number(c, n[1], key)};
}

void read_sensor(const Ctx& c, const YAML::Node& n, sim::SensorSpec* s) {
    check_keys(c, n, "sensor",
               {"name", "beams", "elevation_deg", "points_per_beam", "azimuth_fov_deg", "mount_height", "min_range",
                "max_range", "range_noise_std", "dropout", "intensity_noise_std"});
    if (n["name"]) s->name = n["name"].as<std::string>();
    if (n["beams"]) s->beams = get_int(c, n["beams"], "beams");
    if (const YAML::Node e = n["elevation_deg"]) {
        if (e.IsMap()) {
            check_keys(c, e, "sensor.elevation_deg", {"min", "max"});
            LSF_CHECK(e["min"] && e["max"], "%s: elevation_deg needs min and max", c.at(e).c_str());
            s->elevation_min_deg = get_number(c, e["min"], "elevation_deg.min");
            s->elevation_max_deg = get_number(c, e["max"], "elevation_deg.max");
        } else {
            LSF_CHECK(e.IsSequence(), "%s: elevation_deg must be {min, max} or a list of angles", c.at(e).c_str());
            s->elevation_list_deg.clear();
            for (size_t i = 0; i < e.size(); ++i) s->elevation_list_deg.push_back(get_number(c, e[i], "elevation_deg"));
        }
    }
    if (n["points_per_beam"]) s->points_per_beam = get_int(c, n["points_per_beam"], "points_per_beam");
    if (n["azimuth_fov_deg"]) s->azimuth_fov_deg = get_pair<double>(c, n["azimuth_fov_deg"], "azimuth_fov_deg");
    if (n["mount_height"]) s->mount_height = get_number(c, n["mount_height"], "mount_height");
    if (n["min_range"]) s->min_range = get_number(c, n["min_range"], "min_range");
    if (n["max_range"]) s->max_range = get_number(c, n["max_range"], "max_range");
    if (n["range_noise_std"]) s->range_noise_std = get_number(c, n["range_noise_std"], "range_noise_std");
    if (n["dropout"]) s->dropout = get_number(c, n["dropout"], "dropout");
    if (n["intensity_noise_std"])
        s->intensity_noise_std = get_number(c, n["intensity_noise_std"], "intensity_noise_std");
}

void read_scene(const Ctx& c, const YAML::Node& n, sim::SceneSpec* s) {
    check_keys(c, n, "scene", {"label_fov_deg", "label_max_range", "classes", "clutter", "parked_fraction", "ground"});
    if (n["label_fov_deg"]) s->label_fov_deg = get_pair<double>(c, n["label_fov_deg"], "label_fov_deg");
    if (n["label_max_range"]) s->label_max_range = get_number(c, n["label_max_range"], "label_max_range");
    if (const YAML::Node cl = n["classes"]) {
        LSF_CHECK(cl.IsMap(), "%s: scene.classes must be a mapping Name: {...}", c.at(cl).c_str());
        s->classes.clear();
        for (auto it = cl.begin(); it != cl.end(); ++it) {
            std::string name = it->first.as<std::string>();
            ClassSpec k;
            try {
                k = sim::default_class(name);
            } catch (const Error&) {
                LSF_FAIL("%s: unknown class '%s' (the simulator builds Car, Pedestrian, Cyclist)",
                         c.at(it->first).c_str(), name.c_str());
            }
            const YAML::Node v = it->second;
            check_keys(c, v, "scene.classes." + name, {"count", "length", "width", "height"});
            if (v["count"]) k.count = get_pair<int>(c, v["count"], name + ".count");
            if (v["length"]) k.length = get_pair<double>(c, v["length"], name + ".length");
            if (v["width"]) k.width = get_pair<double>(c, v["width"], name + ".width");
            if (v["height"]) k.height = get_pair<double>(c, v["height"], name + ".height");
            s->classes.push_back(k);
        }
    }
    if (const YAML::Node k = n["clutter"]) {
        check_keys(c, k, "scene.clutter", {"buildings", "walls", "poles", "trees"});
        if (k["buildings"]) s->buildings = get_pair<int>(c, k["buildings"], "buildings");
        if (k["walls"]) s->walls = get_pair<int>(c, k["walls"], "walls");
        if (k["poles"]) s->poles = get_pair<int>(c, k["poles"], "poles");
        if (k["trees"]) s->trees = get_pair<int>(c, k["trees"], "trees");
    }
    if (n["parked_fraction"]) s->parked_fraction = get_number(c, n["parked_fraction"], "parked_fraction");
    if (const YAML::Node g = n["ground"]) {
        check_keys(c, g, "scene.ground", {"slope_deg_max", "roughness"});
        if (g["slope_deg_max"]) s->slope_deg_max = get_number(c, g["slope_deg_max"], "slope_deg_max");
        if (g["roughness"]) s->roughness = get_number(c, g["roughness"], "roughness");
    }
}

// Shortest text that reads back to exactly v, without an exponent for ordinary magnitudes
// (120, not 1.2e+02).
std::string num(double v) {
    int digits = std::fabs(v) >= 1 ? int(std::floor(std::log10(std::fabs(v)))) + 1 : 1;
    for (int p = std::max(1, digits); p <= 17; ++p) {
        std::string s = strprintf("%.*g", p, v);
        if (std::strtod(s.c_str(), nullptr) == v) return s;
    }
    return format_double_exact(v);
}
std::string num(int v) { return std::to_string(v); }
template <class T>
std::string pair(const std::array<T, 2>& v) {
    return "[" + num(v[0]) + ", " + num(v[1]) + "]";
}

}  // namespace

SimProfile parse_sim_profile(const std::string& text, const std::string& name) {
    Ctx c{name};
    YAML::Node root;
    try {
        root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
        LSF_FAIL("%s:%d: YAML syntax error: %s", name.c_str(), e.mark.line + 1, e.msg.c_str());
    }
    SimProfile p;
    try {
        check_keys(c, root, "(top level)", {"sensor", "scene", "generated"});
        LSF_CHECK(root["sensor"], "%s: the profile needs a 'sensor' section", name.c_str());
        read_sensor(c, root["sensor"], &p.sensor);
        if (root["scene"]) read_scene(c, root["scene"], &p.scene);
    } catch (const YAML::Exception& e) {
        LSF_FAIL("%s:%d: %s", name.c_str(), e.mark.line + 1, e.msg.c_str());
    }
    if (p.scene.classes.empty()) p.scene.classes = sim::default_classes();
    sim::validate_profile(p, name);
    return p;
}

SimProfile load_sim_profile(const std::string& path) { return parse_sim_profile(read_file_text(path), path); }

std::string sim_profile_to_yaml(const SimProfile& p, uint64_t seed, int64_t frames, int64_t val_frames) {
    const sim::SensorSpec& s = p.sensor;
    const sim::SceneSpec& c = p.scene;
    std::string y = "# lsf simulate profile (docs/simulator.md); the exact profile and seed of this dataset\n";
    std::string name;
    for (char ch : s.name) name += (ch == '"' || ch == '\\') ? std::string("\\") + ch : std::string(1, ch);
    y += "sensor:\n  name: \"" + name + "\"\n  beams: " + std::to_string(s.beams) + "\n";
    if (s.elevation_list_deg.empty()) {
        y += "  elevation_deg: {min: " + num(s.elevation_min_deg) + ", max: " + num(s.elevation_max_deg) + "}\n";
    } else {
        y += "  elevation_deg: [";
        for (size_t i = 0; i < s.elevation_list_deg.size(); ++i) y += (i ? ", " : "") + num(s.elevation_list_deg[i]);
        y += "]\n";
    }
    y += "  points_per_beam: " + std::to_string(s.points_per_beam) + "\n";
    y += "  azimuth_fov_deg: " + pair(s.azimuth_fov_deg) + "\n";
    y += "  mount_height: " + num(s.mount_height) + "\n  min_range: " + num(s.min_range) + "\n";
    y += "  max_range: " + num(s.max_range) + "\n  range_noise_std: " + num(s.range_noise_std) + "\n";
    y += "  dropout: " + num(s.dropout) + "\n  intensity_noise_std: " + num(s.intensity_noise_std) + "\n";
    y += "scene:\n  label_fov_deg: " + pair(c.label_fov_deg) + "\n  label_max_range: " + num(c.label_max_range) + "\n";
    y += "  classes:\n";
    for (const ClassSpec& k : c.classes)
        y += "    " + k.name + ": {count: " + pair(k.count) + ", length: " + pair(k.length) +
             ", width: " + pair(k.width) + ", height: " + pair(k.height) + "}\n";
    y += "  clutter: {buildings: " + pair(c.buildings) + ", walls: " + pair(c.walls) + ", poles: " + pair(c.poles) +
         ", trees: " + pair(c.trees) + "}\n";
    y += "  parked_fraction: " + num(c.parked_fraction) + "\n";
    y += "  ground: {slope_deg_max: " + num(c.slope_deg_max) + ", roughness: " + num(c.roughness) + "}\n";
    y += "generated: {seed: " + std::to_string(seed) + ", frames: " + std::to_string(frames) +
         ", val_frames: " + std::to_string(val_frames) + "}\n";
    return y;
}

}  // namespace lsf::app
