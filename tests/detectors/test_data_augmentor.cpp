// The DATA_AUGMENTOR pipeline (detectors/datasets/augmentor/data_augmentor.h) through
// DetectionDataset on a tiny simulated root: each baseline augmentation applied by the loader is its
// lib/augment kernel called on the loaded frame with the item's RNG stream (same draws, same
// result), it changes the frame, DISABLE_AUG_LIST skips it, list order is kept, results depend on
// (seed, epoch, index) only and not on the thread count; bad values are errors naming the config
// file and the key; every shipped config's augmentor validates.
#include <gtest/gtest.h>

#include <omp.h>

#include <filesystem>

#include "detectors/config/config.h"
#include "detectors/datasets/augmentor/data_augmentor.h"
#include "detectors/datasets/dataset.h"
#include "tests/detectors/sim_fixture.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::det::test;

namespace {

const std::string kData = std::string(LSF_SOURCE_DIR) + "/data";

// sim/second.yaml shrunk as tiny_sim_second(), with DATA_AUGMENTOR = `list` (YAML list entries).
DetectorConfig config_with(const std::string& list, const std::string& disable = "['placeholder']",
                           const std::string& extra = "") {
    ConfigLoadOptions o;
    o.data_dir = kData;
    DetectorConfig c = load_config_string(
        "_BASE_CONFIG_: cfgs/sim/second.yaml\n"
        "DATA_CONFIG:\n"
        "    DATA_AUGMENTOR:\n"
        "        DISABLE_AUG_LIST: " +
            disable +
            "\n"
            "        AUG_CONFIG_LIST:\n" +
            list + extra,
        "aug_test.yaml", o);
    apply_overrides(
        c, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1", "MODEL.BACKBONE_3D.NUM_FILTERS=4,8,16,16,32",
            "MODEL.MAP_TO_BEV.NUM_BEV_FEATURES=64", "MODEL.BACKBONE_2D.LAYER_NUMS=1,1",
            "MODEL.BACKBONE_2D.NUM_FILTERS=16,32", "MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=32,32"});
    return c;
}

const std::string& root() {
    static const std::string r = make_sim_root("augmentor", 2);
    return r;
}

std::string probs(int n, double p) {
    std::string s = "[";
    for (int i = 0; i < n; ++i) s += (i ? ", " : "") + std::to_string(p);
    return s + "]";
}

const char* kRos = "            - NAME: random_object_scaling\n              SCALE_UNIFORM_NOISE: [0.8, 1.2]\n";
const char* kSn = "            - NAME: normalize_object_size\n              SIZE_RES: [0.3, 0.2, 0.1]\n";
const char* kRot =
    "            - NAME: random_object_rotation\n              ROT_PROB: 0.9\n"
    "              ROT_UNIFORM_NOISE: [-0.6, 0.6]\n";
const std::string kDown =
    "            - NAME: random_beam_downsample\n              BEAM: 32\n"
    "              FILTER_GT_BOXES: True\n              MIN_POINTS_OF_GT: 10\n"
    "              BEAM_PROB: " +
    probs(32, 0.5) + "\n              PHI_THRESHOLD: 0.03\n";
const std::string kUp =
    "            - NAME: random_beam_upsample\n              BEAM: 32\n"
    "              BEAM_PROB: " +
    probs(32, 0.5) + "\n              PHI_THRESHOLD: 0.03\n";
const char* kPa =
    "            - NAME: pa_aug\n              EXP_NAME: 'dropout_p05_swap_p05_mix_p05_sparse20_p05_noise10_p05'\n";

// Kernel configs written out by hand from the YAML above (not through the loader's translation).
void ros(Rng& rng, augment::AugFrame* f) {
    augment::ObjectScalingConfig c;
    c.range = {0.8, 1.2};
    c.classes = {"Car"};
    augment::random_object_scaling(c, rng, f);
}
void sn(Rng&, augment::AugFrame* f) {
    augment::ObjectSizeConfig c;
    c.size_res = {0.3, 0.2, 0.1};
    c.classes = {"Car"};
    augment::normalize_object_size(c, f);
}
void rot(Rng& rng, augment::AugFrame* f) {
    augment::ObjectRotationConfig c;
    c.prob = 0.9;
    c.range = {-0.6, 0.6};
    c.classes = {"Car"};
    augment::random_object_rotation(c, rng, f);
}
void down(Rng& rng, augment::AugFrame* f) {
    augment::BeamDownsampleConfig c;
    c.keep_prob.assign(32, 0.5);
    c.kmeans_beams = 32;
    c.min_points_of_gt = 10;
    augment::random_beam_downsample(c, rng, f);
}
void up(Rng& rng, augment::AugFrame* f) {
    augment::BeamUpsampleConfig c;
    c.pair_prob.assign(32, 0.5);
    c.max_dphi = 0.03;
    c.kmeans_beams = 32;
    augment::random_beam_upsample(c, rng, f);
}
void pa(Rng& rng, augment::AugFrame* f) {  // on the Car boxes only; the pedestrians are dropped later anyway
    std::vector<uint8_t> car(f->boxes.size());
    for (size_t j = 0; j < car.size(); ++j) car[j] = f->names[j] == "Car";
    augment::filter_boxes(f, car);
    augment::part_aware_augment(
        augment::part_aware_config_from_string("dropout_p05_swap_p05_mix_p05_sparse20_p05_noise10_p05"), rng, f);
}

using Kernel = void (*)(Rng&, augment::AugFrame*);

// Frame i of ds as get_item(i, seed, epoch) makes it when the augmentation list is `kernels`.
FrameData by_hand(const DetectionDataset& ds, int64_t i, uint64_t seed, int64_t epoch,
                  const std::vector<Kernel>& kernels) {
    Rng rng = DetectionDataset::item_rng(i, seed, epoch);
    augment::AugFrame a = ds.load_frame(i);
    for (Kernel k : kernels) k(rng, &a);
    return ds.finish_frame(std::move(a), rng, "by hand");
}

void expect_same(const FrameData& a, const FrameData& b) {
    EXPECT_EQ(a.points, b.points);
    EXPECT_EQ(a.gt.boxes, b.gt.boxes);
    EXPECT_EQ(a.gt.labels, b.gt.labels);
}

struct Case {
    const char* name;
    std::string yaml;
    Kernel kernel;
    bool random;  // draws from the stream (SN does not)
};

std::vector<Case> cases() {
    return {{"random_object_scaling", kRos, ros, true},  {"normalize_object_size", kSn, sn, false},
            {"random_object_rotation", kRot, rot, true}, {"random_beam_downsample", kDown, down, true},
            {"random_beam_upsample", kUp, up, true},     {"pa_aug", kPa, pa, true}};
}

}  // namespace

TEST(DataAugmentor, EachAugmentationIsItsKernelOnTheItemStream) {
    for (const Case& c : cases()) {
        SCOPED_TRACE(c.name);
        DetectionDataset ds(config_with(c.yaml), root(), true);
        DetectionDataset off(config_with(c.yaml, std::string("['") + c.name + "']"), root(), true);
        ASSERT_EQ(ds.augmentor()->steps().size(), 1u);
        ASSERT_TRUE(off.augmentor()->steps().empty());
        for (int64_t i = 0; i < ds.size(); ++i) {
            const FrameData got = ds.get_item(i, 11, 2);
            expect_same(got, by_hand(ds, i, 11, 2, {c.kernel}));
            const FrameData plain = off.get_item(i, 11, 2);  // disabled: the frame as loaded
            expect_same(plain, by_hand(ds, i, 11, 2, {}));
            EXPECT_NE(got.points, plain.points);  // the augmentation did something
            expect_same(ds.get_item(i, 11, 2), got);
            if (c.random) EXPECT_NE(ds.get_item(i, 12, 2).points, got.points);
        }
    }
}

TEST(DataAugmentor, StepsRunInListOrderWithTheWorldRunAsOneStep) {
    const std::string world =
        "            - NAME: random_world_flip\n              ALONG_AXIS_LIST: ['x']\n"
        "            - NAME: random_world_rotation\n              WORLD_ROT_ANGLE: [-0.5, 0.5]\n"
        "            - NAME: random_world_scaling\n              WORLD_SCALE_RANGE: [0.9, 1.1]\n";
    DetectionDataset a(config_with(std::string(kRos) + kRot + world), root(), true);
    DetectionDataset b(config_with(std::string(kRot) + kRos + world), root(), true);
    ASSERT_EQ(a.augmentor()->steps().size(), 3u);
    EXPECT_EQ(a.augmentor()->steps()[2].name, "random_world_flip+random_world_rotation+random_world_scaling");
    augment::GlobalAugConfig g;
    g.flip_x = true;
    g.flip_y = false;
    g.rotation = {-0.5, 0.5};
    g.scaling = {0.9, 1.1};
    auto world_k = [](Rng& rng, augment::AugFrame* f) {
        augment::GlobalAugConfig w;
        w.flip_x = true;
        w.flip_y = false;
        w.rotation = {-0.5, 0.5};
        w.scaling = {0.9, 1.1};
        augment::apply_global(augment::draw_global(w, rng), f);
    };
    const FrameData fa = a.get_item(0, 5, 0), fb = b.get_item(0, 5, 0);
    expect_same(fa, by_hand(a, 0, 5, 0, {ros, rot, world_k}));
    expect_same(fb, by_hand(b, 0, 5, 0, {rot, ros, world_k}));
    EXPECT_NE(fa.points, fb.points);
    EXPECT_EQ(a.global_augmentation().rotation, g.rotation);  // the LSF replay sees the same world run
}

TEST(DataAugmentor, ThreadCountIndependent) {
    std::string all;
    for (const Case& c : cases()) all += c.yaml;
    DetectionDataset ds(config_with(all), root(), true);
    const FrameData many = ds.get_item(1, 3, 1);
    const int n = omp_get_max_threads();
    omp_set_num_threads(1);
    const FrameData one = ds.get_item(1, 3, 1);
    omp_set_num_threads(n);
    expect_same(many, one);
}

TEST(DataAugmentor, BeamLabelsAreMadeBeforeTheCrops) {
    // Without an LSF section the loader labels beams only when a beam step needs them.
    DetectionDataset plain(config_with(kRos), root(), true), beams(config_with(kDown), root(), true);
    int b0 = -1, b1 = -1;
    const augment::AugFrame p = plain.load_frame(0, &b0), q = beams.load_frame(0, &b1);
    EXPECT_EQ(b0, 0);
    EXPECT_EQ(b1, 32);  // the ring files of the 32-beam simulation
    ASSERT_EQ(q.points.ring.size(), size_t(q.points.size()));
}

TEST(DataAugmentor, BadValuesNameTheFileAndKey) {
    struct Bad {
        std::string yaml, key;
    };
    const std::vector<Bad> bad = {
        {"            - NAME: random_object_scaling\n              SCALE_UNIFORM_NOISE: [1.2, 0.8]\n",
         "AUG_CONFIG_LIST.0.SCALE_UNIFORM_NOISE"},
        {"            - NAME: normalize_object_size\n              SIZE_RES: [0.1, 0.2]\n",
         "AUG_CONFIG_LIST.0.SIZE_RES"},
        {"            - NAME: random_object_rotation\n              ROT_PROB: 1.5\n", "AUG_CONFIG_LIST.0.ROT_PROB"},
        {"            - NAME: random_beam_downsample\n              BEAM: 32\n              BEAM_PROB: [0.5, 0.5]\n",
         "AUG_CONFIG_LIST.0.BEAM_PROB"},
        {"            - NAME: random_beam_downsample\n              BEAM: 300\n              BEAM_PROB: [0.5]\n",
         "AUG_CONFIG_LIST.0.BEAM"},
        {"            - NAME: random_beam_upsample\n              BEAM: 32\n              BEAM_PROB: [0.5]\n"
         "              PHI_THRESHOLD: 0\n",
         "AUG_CONFIG_LIST.0.PHI_THRESHOLD"},
        {"            - NAME: random_beam_downsample\n              BEAM: 2\n              BEAM_PROB: [0.5, 1.5]\n",
         "AUG_CONFIG_LIST.0.BEAM_PROB"},
        {std::string(kRos) + "            - NAME: pa_aug\n              EXP_NAME: 'dropout_p02_random'\n",
         "AUG_CONFIG_LIST.1.EXP_NAME"},
        {"            - NAME: random_world_rotation\n              WORLD_ROT_ANGLE: [0.5]\n",
         "AUG_CONFIG_LIST.0.WORLD_ROT_ANGLE"},
    };
    for (const Bad& b : bad) {
        const std::string e = lsf::test::error_of([&] { DataAugmentor a(config_with(b.yaml)); });
        EXPECT_NE(e.find("aug_test.yaml"), std::string::npos) << e;
        EXPECT_NE(e.find(b.key), std::string::npos) << e;
    }
    // Unknown keys are errors of the config reader (strict schema).
    const std::string e = lsf::test::error_of(
        [] { config_with("            - NAME: random_beam_downsample\n              BEAM_PROBS: [0.5]\n"); });
    EXPECT_NE(e.find("BEAM_PROBS"), std::string::npos) << e;
    // A frame with more beams than BEAM_PROB lists: the error names the entry.
    DetectionDataset few(config_with("            - NAME: random_beam_downsample\n              BEAM: 16\n"
                                     "              BEAM_PROB: " +
                                     probs(16, 0.5) + "\n"),
                         root(), true);
    const std::string f = lsf::test::error_of([&] { few.get_item(0, 1, 0); });
    EXPECT_NE(f.find("AUG_CONFIG_LIST.0"), std::string::npos) << f;
    EXPECT_NE(f.find("random_beam_downsample"), std::string::npos) << f;
}

TEST(DataAugmentor, LsfCandidateViewsRefuseObjectAugmentations) {
    const std::string lsf_section =
        "LSF:\n    CANDIDATES: ['32', '16']\n    FCA: {WEIGHT: 0.0}\n    GERA: {WEIGHT: 0.0}\n";
    const std::string e = lsf::test::error_of(
        [&] { DetectionDataset d(config_with(kRos, "['placeholder']", lsf_section), root(), true); });
    EXPECT_NE(e.find("random_object_scaling"), std::string::npos) << e;
    EXPECT_NE(e.find("aug_test.yaml"), std::string::npos) << e;
    EXPECT_NO_THROW(DetectionDataset(config_with(kRos, "['random_object_scaling']", lsf_section), root(), true));
    const std::string rot_then_flip =
        "            - NAME: random_world_rotation\n              WORLD_ROT_ANGLE: [-0.5, 0.5]\n"
        "            - NAME: random_world_flip\n              ALONG_AXIS_LIST: ['x']\n";
    const std::string w = lsf::test::error_of(
        [&] { DetectionDataset d(config_with(rot_then_flip, "['placeholder']", lsf_section), root(), true); });
    EXPECT_NE(w.find("one world transform"), std::string::npos) << w;
    DetectionDataset plain(config_with(rot_then_flip), root(), true);  // without LSF: two steps, in list order
    EXPECT_EQ(plain.augmentor()->steps().size(), 2u);
}

TEST(DataAugmentor, EveryShippedConfigValidates) {
    int n = 0, baselines = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(kData + "/cfgs")) {
        const std::string p = e.path().string();
        if (e.path().extension() != ".yaml" || p.find("/dataset_") != std::string::npos) continue;
        SCOPED_TRACE(p);
        const DetectorConfig c = load_config(p);
        DataAugmentor a(c);
        baselines += !a.first_object_step().empty();
        ++n;
    }
    EXPECT_GE(n, 20);
    EXPECT_GE(baselines, 8);  // at least sim/ and waymo/ second_iou_{ros,sn,rbrs,pa_aug}
}
