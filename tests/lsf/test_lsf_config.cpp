// Tests of the LSF config section (detectors/config/lsf_schema.h, detectors/lsf/options.h): the
// docs/method.md defaults, reading every key, strict keys (unknown ones name the file, line and
// path), validation of the enumerated values and the candidate list, --set, the YAML round trip,
// and the typed options.
#include <gtest/gtest.h>

#include <string>

#include "detectors/config/config.h"
#include "detectors/lsf/options.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using lsf::test::error_of;

namespace {

const std::string kData = std::string(LSF_SOURCE_DIR) + "/data";
const std::string kBase = "_BASE_CONFIG_: cfgs/kitti_models/second.yaml\n";

DetectorConfig from_text(const std::string& text) {
    ConfigLoadOptions o;
    o.data_dir = kData;
    return load_config_string(kBase + text, "lsf_test.yaml", o);
}

}  // namespace

TEST(LsfConfig, DefaultsAreMethodSection8) {
    const LsfConfig c;
    EXPECT_EQ(c.candidates, (std::vector<std::string>{"64", "32", "16^"}));
    EXPECT_EQ(c.beam_label, "auto");
    EXPECT_EQ(c.selection, "confidence");
    EXPECT_EQ(c.selection_iou_thresh, 0.7);
    EXPECT_EQ(c.teacher_init, "augmented");
    EXPECT_EQ(c.teacher.mode, "frozen");
    EXPECT_EQ(c.teacher.ema_momentum, 0.999);
    EXPECT_TRUE(c.teacher.ema_after_step);
    EXPECT_EQ(c.fca.weight, 1.0);
    EXPECT_EQ(c.fca.mode, "roi_pooled");
    EXPECT_EQ(c.gera.weight, 5.0);
    EXPECT_EQ(c.gera.lambda, 1.0);
    EXPECT_EQ(c.gera.eps, 1.0);
    EXPECT_TRUE(c.gera.normalize_plan);
    EXPECT_FALSE(c.gera.wrap_heading);
    EXPECT_TRUE(c.gera.detach_bev);
    EXPECT_NO_THROW(validate_lsf_config(c, "defaults"));
}

TEST(LsfConfig, ReadsEveryKeyAndRoundTrips) {
    DetectorConfig c = from_text(
        "LSF:\n"
        "    CANDIDATES: ['64', '32', '32^', '16', '16^']\n"
        "    BEAM_LABEL: kmeans\n"
        "    SELECTION: random\n"
        "    SELECTION_IOU_THRESH: 0.6\n"
        "    TEACHER_INIT: source_only\n"
        "    TEACHER: {MODE: ema, EMA_MOMENTUM: 0.99, EMA_AFTER_STEP: False}\n"
        "    FCA: {WEIGHT: 0.5, MODE: roi_mask}\n"
        "    GERA: {WEIGHT: 2.0, LAMBDA: 3.0, EPS: 0.5, NORMALIZE_PLAN: False, WRAP_HEADING: True, DETACH_BEV: False}\n");
    ASSERT_TRUE(c.lsf);
    const LsfConfig& l = *c.lsf;
    EXPECT_EQ(l.candidates.size(), 5u);
    EXPECT_EQ(l.candidates[2], "32^");
    EXPECT_EQ(l.beam_label, "kmeans");
    EXPECT_EQ(l.selection_iou_thresh, 0.6);
    EXPECT_EQ(l.teacher.ema_momentum, 0.99);
    EXPECT_FALSE(l.teacher.ema_after_step);
    EXPECT_EQ(l.fca.weight, 0.5);
    EXPECT_EQ(l.gera.lambda, 3.0);
    EXPECT_FALSE(l.gera.normalize_plan);
    EXPECT_TRUE(l.gera.wrap_heading);
    EXPECT_FALSE(l.gera.detach_bev);
    EXPECT_NO_THROW(validate_config(c));
    EXPECT_EQ(selection_mode(l), SelectionMode::Random);
    EXPECT_EQ(fca_mode(l), FcaMode::RoiMask);
    EXPECT_EQ(teacher_mode(l), TeacherMode::Ema);
    EXPECT_EQ(teacher_init(l), TeacherInit::SourceOnly);
    EXPECT_EQ(beam_label_method(l), beams::BeamMethod::KMeans);
    const GeraOptions g = gera_options(l);
    EXPECT_EQ(g.lambda, 3.0);
    EXPECT_EQ(g.eps, 0.5);
    EXPECT_FALSE(g.normalize_plan);
    EXPECT_TRUE(g.wrap_heading);
    const std::string yaml = config_to_yaml(c);
    EXPECT_NE(yaml.find("LSF:"), std::string::npos);
    EXPECT_EQ(config_to_yaml(load_config_string(yaml, "again.yaml")), yaml);
    // Partial sections keep the other defaults; no section, no LSF in the printed config.
    DetectorConfig p = from_text("LSF:\n    FCA: {MODE: roi_mask}\n");
    EXPECT_EQ(p.lsf->fca.weight, 1.0);
    EXPECT_EQ(p.lsf->gera.weight, 5.0);
    DetectorConfig none = from_text("");
    EXPECT_FALSE(none.lsf);
    EXPECT_EQ(config_to_yaml(none).find("LSF"), std::string::npos);
}

TEST(LsfConfig, UnknownKeysAreErrors) {
    std::string e = error_of([] { from_text("LSF:\n    FCA: {WEIGHT: 1.0, MODEE: roi_mask}\n"); });
    EXPECT_NE(e.find("lsf_test.yaml:"), std::string::npos) << e;
    EXPECT_NE(e.find("LSF.FCA.MODEE"), std::string::npos) << e;
    EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
    e = error_of([] { from_text("LSF:\n    ALPHA: 1.0\n"); });
    EXPECT_NE(e.find("LSF.ALPHA"), std::string::npos) << e;
    e = error_of([] { from_text("LSF:\n    GERA: {LAMBDA: one}\n"); });
    EXPECT_NE(e.find("LSF.GERA.LAMBDA"), std::string::npos) << e;
}

TEST(LsfConfig, ValidationNamesTheBadValue) {
    auto invalid = [](const std::string& text) { return error_of([&] { validate_config(from_text(text)); }); };
    std::string e = invalid("LSF:\n    FCA: {MODE: roi_align}\n");
    EXPECT_NE(e.find("LSF.FCA.MODE"), std::string::npos) << e;
    EXPECT_NE(e.find("roi_align"), std::string::npos) << e;
    e = invalid("LSF:\n    CANDIDATES: ['64', '12x']\n");
    EXPECT_NE(e.find("LSF.CANDIDATES"), std::string::npos) << e;
    EXPECT_NE(e.find("'12x'"), std::string::npos) << e;
    EXPECT_NE(invalid("LSF:\n    SELECTION: greedy\n").find("LSF.SELECTION"), std::string::npos);
    EXPECT_NE(invalid("LSF:\n    TEACHER: {MODE: mean}\n").find("LSF.TEACHER.MODE"), std::string::npos);
    EXPECT_NE(invalid("LSF:\n    TEACHER: {EMA_MOMENTUM: 1.5}\n").find("EMA_MOMENTUM"), std::string::npos);
    EXPECT_NE(invalid("LSF:\n    GERA: {EPS: 0}\n").find("LSF.GERA.EPS"), std::string::npos);
    EXPECT_NE(invalid("LSF:\n    BEAM_LABEL: rows\n").find("LSF.BEAM_LABEL"), std::string::npos);
    EXPECT_NE(invalid("LSF:\n    TEACHER_INIT: scratch\n").find("LSF.TEACHER_INIT"), std::string::npos);
    EXPECT_NE(invalid("LSF:\n    SELECTION_IOU_THRESH: 1.0\n").find("SELECTION_IOU_THRESH"), std::string::npos);
}

TEST(LsfConfig, SetOverrides) {
    DetectorConfig c = from_text("LSF:\n    SELECTION: confidence\n");
    apply_overrides(c, {"LSF.GERA.LAMBDA", "2", "LSF.CANDIDATES=64,32^", "LSF.FCA.MODE", "roi_mask"});
    EXPECT_EQ(c.lsf->gera.lambda, 2.0);
    EXPECT_EQ(c.lsf->candidates, (std::vector<std::string>{"64", "32^"}));
    EXPECT_EQ(c.lsf->fca.mode, "roi_mask");
    DetectorConfig none = from_text("");
    EXPECT_NE(error_of([&] { apply_override(none, "LSF.FCA.MODE", "roi_mask"); }), "");
}
