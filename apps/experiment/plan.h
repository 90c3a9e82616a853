// The plan of a cross-sensor experiment (`lsf experiment`, docs/experiments.md): the domains (simulated
// with `lsf simulate` or an existing KITTI-format root), the source domain the models train on, the
// target domains they are evaluated on (ST3D / LSF protocol, method spec §11), the model rows as
// chains of `lsf train` stages, optional Oracle rows and the beam-downsampled validation variants of
// LSF's Fig. 4. Read from YAML with strict keys; errors name the file, line and key.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace lsf::exp {

// A beam-downsampled copy of a domain (`lsf downsample --beams B [--halve]`): "32", "32^", "16^".
struct Variant {
    std::string label;  // as written in the plan ("32^"; "32*" is read as "32^")
    int beams = 0;
    bool halve = false;
};

struct Domain {
    std::string name;   // the plan's key; folder names and table keys
    std::string label;  // for tables and plots (default: name)
    // Simulated (profile set) or real (root set), exactly one of the two.
    std::string profile;  // resolved path of a data/sensors/ YAML
    int64_t frames = 0, val_frames = 0;
    uint64_t sim_seed = 0;
    std::string root;                    // an existing KITTI-format root
    std::string split = "val";           // evaluation split
    std::vector<std::string> train_set;  // `lsf train --set` tokens when a model trains on this domain
    std::vector<std::string> eval_set;   // `lsf test --set` tokens when evaluating on it (opaque)
    // easy | moderate | hard | overall | reported (eval.json's "reported" entry): the value the tables
    // report (eval_reader.h).
    std::string difficulty = "moderate";
    std::string beams_label = "64";  // x-axis label of the full-beam version (Fig. 4)
    std::vector<Variant> variants;
    bool simulated() const { return !profile.empty(); }
};

// Where a stage's --pretrained_model / --teacher comes from: an earlier stage of the same row, or the
// final (or a named) stage of another row, same seed.
struct StageRef {
    std::string row, stage;  // empty row: none
    bool empty() const { return row.empty(); }
};

struct Stage {
    std::string name;
    std::string cfg;               // resolved config path
    int epochs = 0;                // resolved: the plan's EPOCHS, else the config's NUM_EPOCHS
    std::vector<std::string> set;  // extra `lsf train --set` tokens
    StageRef pretrained, teacher;
    // TARGET_DATA: a self-training stage's (SELF_TRAIN, ST3D) unlabelled target domain; its training
    // frames are read through DATA_CONFIG_TAR (target_data_set).
    std::string target_data;
};

struct Row {
    std::string name, label;
    std::string train_domain;  // SOURCE, or the ORACLE domain
    std::string oracle;        // non-empty: an Oracle row of this target domain
    std::vector<Stage> stages;
};

struct Plan {
    std::string file;  // where it was read from (errors)
    std::string name, description;
    std::string cls = "Car";           // the class whose AP the tables report
    int seeds = 1;                     // default seed count (--seeds overrides)
    uint64_t seed_base = 666;          // `lsf train --seed` of seed index 0 (then +1, +2, ...)
    std::string source;                // domain name
    std::vector<std::string> targets;  // domain names (table columns, averaged)
    bool eval_source = false;          // also evaluate every row on the source domain (a column, not averaged)
    std::string baseline;              // the Source Only row Closed Gap starts from (default: the first row)
    std::vector<Domain> domains;
    std::vector<Row> rows;  // in an order where every referenced row comes first

    const Domain& domain(const std::string& name) const;
    const Row& row(const std::string& name) const;
    // Domains a row is evaluated on (its name and, for variants, "NAME@32h"-style ids; see eval_ids).
    std::vector<std::string> eval_domains(const Row& r) const;
};

// The `lsf train --set` tokens that point a self-training stage at domain d stored at `root`:
// DATA_CONFIG_TAR.DATA_PATH=root, then each of d's EVAL_SET tokens of DATA_CONFIG (SHIFT_COOR, the
// FOV crop, ...) applied to DATA_CONFIG_TAR, so the target is read as it is evaluated.
std::vector<std::string> target_data_set(const Domain& d, const std::string& root);

// The id of a variant of domain d ("kitti@32h" for 32^): folder and table key.
std::string variant_id(const Domain& d, const Variant& v);

// Reads and checks a plan: strict keys, every domain / row / stage reference resolved, configs found
// and loaded (their NUM_EPOCHS read), no reference cycles. Relative CFG / PROFILE / ROOT paths are
// looked up next to the plan, then in the repository's data/ folder (cfgs/..., sensors/NAME.yaml).
Plan load_plan(const std::string& path);
Plan load_plan_string(const std::string& yaml, const std::string& name, const std::string& base_dir);

}  // namespace lsf::exp
