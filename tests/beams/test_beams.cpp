// Beam labelling and downsampling tests (docs/method.md): scan-order labels on the real raw KITTI
// scans (exactly 64 beams), clear errors on cropped / shuffled files, K-means on a synthetic
// sensor with known elevations, the nuScenes ring field (numbered from the bottom), and the
// kept beams / point fractions of 32, 16, 32*, 16*. Prints the in-memory timing per scan.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>

#include "lib/beams/beams.h"
#include "lib/core/check.h"
#include "lib/core/rng.h"

using namespace lsf;
using namespace lsf::beams;

namespace {
const std::string kReal = LSF_REAL_DATA_DIR;

// Raw float32 N x dim file (the test links lsf_beams only, not the I/O library).
bool read_bin(const std::string& path, int dim, PointCloud* pc) {
    std::ifstream f(path, std::ios::binary);
    if (!f) return false;
    std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    std::vector<float> v(bytes.size() / 4);
    std::memcpy(v.data(), bytes.data(), v.size() * 4);
    pc->dim = 4;
    pc->data.clear();
    pc->ring.clear();
    for (size_t i = 0; i + size_t(dim) <= v.size(); i += size_t(dim)) {
        pc->data.insert(pc->data.end(), v.begin() + long(i), v.begin() + long(i) + 4);
        if (dim == 5) pc->ring.push_back(uint8_t(v[i + 4]));
    }
    return true;
}

std::string kitti_scan(int i) {
    char b[64];
    std::snprintf(b, sizeof b, "/kitti_openpcdet_pr653/training/velodyne/%06d.bin", i);
    return kReal + b;
}

double elevation(const float* p) { return std::atan2(p[2], std::hypot(p[0], p[1])); }

// A synthetic spinning sensor: `beams` uniform elevations (top first), `ppb` azimuths each.
PointCloud synthetic_scan(int beams, int ppb, double top_deg, double bottom_deg) {
    PointCloud pc;
    for (int b = 0; b < beams; ++b) {
        double el = (top_deg - b * (top_deg - bottom_deg) / (beams - 1)) * M_PI / 180;
        for (int k = 0; k < ppb; ++k) {
            double az = 2 * M_PI * k / ppb, r = 10 + 5 * std::sin(3 * az) + 0.1 * b;
            pc.data.insert(pc.data.end(), {float(r * std::cos(el) * std::cos(az)),
                                           float(r * std::cos(el) * std::sin(az)), float(r * std::sin(el)), 0.5f});
        }
    }
    return pc;
}
}  // namespace

TEST(Beams, ScanOrderGivesExactly64BeamsOnRawKittiScans) {
    PointCloud pc;
    if (!read_bin(kitti_scan(0), 4, &pc)) GTEST_SKIP() << "real data not found at " << kReal;
    for (int f = 0; f < 6; ++f) {
        ASSERT_TRUE(read_bin(kitti_scan(f), 4, &pc));
        BeamLabels l = label_beams(pc, BeamMethod::Auto);
        EXPECT_EQ(l.method, BeamMethod::Scan);
        EXPECT_EQ(l.beams, 64) << "frame " << f;
        std::vector<double> sum(64, 0);
        std::vector<int> cnt(64, 0);
        for (int64_t i = 0; i < pc.size(); ++i) {
            sum[l.ring[size_t(i)]] += elevation(pc.point(i));
            ++cnt[l.ring[size_t(i)]];
        }
        for (int b = 0; b < 64; ++b) {
            EXPECT_GE(cnt[size_t(b)], 700) << "frame " << f << " beam " << b;
            EXPECT_LE(cnt[size_t(b)], 2200);
            if (b) {
                EXPECT_LT(sum[size_t(b)] / cnt[size_t(b)], sum[size_t(b) - 1] / cnt[size_t(b) - 1]);
            }
        }
        EXPECT_NEAR(sum[63] / cnt[63] * 180 / M_PI, -23.55, 0.2);
    }
}

TEST(Beams, DownsamplesRealKittiScansToEvenlySpacedBeams) {
    PointCloud pc;
    if (!read_bin(kitti_scan(0), 4, &pc)) GTEST_SKIP() << "real data not found at " << kReal;
    struct Case {
        int beams;
        bool halve;
        double fraction;
    };
    for (Case c : {Case{32, false, 0.5}, Case{16, false, 0.25}, Case{32, true, 0.25}, Case{16, true, 0.125}}) {
        for (int f = 0; f < 6; ++f) {
            ASSERT_TRUE(read_bin(kitti_scan(f), 4, &pc));
            BeamLabels l = label_beams(pc, BeamMethod::Scan, 64, 64);
            DownsampleStats st;
            PointCloud out = downsample_beams(pc, l, 64 / c.beams, c.halve ? 2 : 1, &st);
            EXPECT_EQ(st.beams_found, 64);
            EXPECT_EQ(st.beams_kept, c.beams);
            EXPECT_EQ(st.points_kept, out.size());
            double frac = double(out.size()) / double(pc.size());
            EXPECT_NEAR(frac, c.fraction, 0.25 * c.fraction) << c.beams << (c.halve ? "*" : "") << " frame " << f;
            // The kept points are exactly those of original rings 63, 63 - r, ... (every r-th from
            // the top, lowest kept), renumbered 0..kept-1 from the top.
            int ratio = 64 / c.beams;
            std::set<int> rings;
            int64_t expect_all = 0;
            for (int64_t i = 0; i < pc.size(); ++i) expect_all += (63 - l.ring[size_t(i)]) % ratio == 0;
            if (!c.halve)
                EXPECT_EQ(out.size(), expect_all);
            else
                EXPECT_NEAR(double(out.size()), expect_all / 2.0, c.beams + 1.0);  // ceil per beam
            for (uint8_t r : out.ring) rings.insert(r);
            EXPECT_EQ(int(rings.size()), c.beams);
            EXPECT_EQ(*rings.rbegin(), c.beams - 1);
            // Evenly spaced: relabelling the output finds the kept beams in order.
            BeamLabels again = label_beams(PointCloud{4, out.data, {}}, BeamMethod::Scan, 64, c.beams);
            EXPECT_EQ(again.ring, out.ring);
        }
    }
}

TEST(Beams, ScanOrderRefusesCroppedAndShuffledFiles) {
    PointCloud pc;
    if (!read_bin(kReal + "/kitti_pointpillars_demo/training/velodyne_reduced/000134.bin", 4, &pc))
        GTEST_SKIP() << "real data not found at " << kReal;
    try {
        label_beams(pc, BeamMethod::Scan);
        FAIL() << "scan order accepted a FOV-cropped file";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("does not apply"), std::string::npos) << e.what();
    }
    EXPECT_EQ(label_beams(pc, BeamMethod::Auto).method, BeamMethod::KMeans);  // Auto falls back
    ASSERT_TRUE(read_bin(kitti_scan(1), 4, &pc));
    PointCloud shuffled = pc;
    std::vector<int64_t> perm = Rng(3).permutation(pc.size());
    for (int64_t i = 0; i < pc.size(); ++i)
        std::copy(pc.point(perm[size_t(i)]), pc.point(perm[size_t(i)]) + 4, shuffled.point(i));
    EXPECT_THROW(label_beams(shuffled, BeamMethod::Scan), Error);
    EXPECT_EQ(label_beams(shuffled, BeamMethod::Auto).method, BeamMethod::KMeans);
    EXPECT_THROW(label_beams(shuffled, BeamMethod::Ring), Error);  // no ring field
}

TEST(Beams, KMeansRecoversKnownElevationsDeterministically) {
    PointCloud pc = synthetic_scan(64, 500, 2.0, -24.0);
    std::vector<uint8_t> truth;
    for (int b = 0; b < 64; ++b) truth.insert(truth.end(), 500, uint8_t(b));
    std::vector<int64_t> perm = Rng(5).permutation(pc.size());  // order must not matter
    PointCloud sh = pc;
    std::vector<uint8_t> sh_truth(truth.size());
    for (int64_t i = 0; i < pc.size(); ++i) {
        std::copy(pc.point(perm[size_t(i)]), pc.point(perm[size_t(i)]) + 4, sh.point(i));
        sh_truth[size_t(i)] = truth[size_t(perm[size_t(i)])];
    }
    EXPECT_EQ(kmeans_elevation_labels(sh, 64), sh_truth);
    EXPECT_EQ(kmeans_elevation_labels(sh, 64), kmeans_elevation_labels(sh, 64));
    BeamLabels l = label_beams(sh, BeamMethod::KMeans, 64);
    EXPECT_EQ(l.beams, 64);
    PointCloud out = downsample_beams(sh, l, 4, 2);
    EXPECT_EQ(out.size(), 16 * 250);
    // The synthetic scan is in firing order, so the scan split agrees with the truth too.
    EXPECT_EQ(label_beams(pc, BeamMethod::Scan).ring, truth);
}

TEST(Beams, RingFieldNumberedFromTheBottomIsFlipped) {
    PointCloud pc;
    std::string path = kReal +
                       "/nuscenes_mmdet3d_demo/samples/LIDAR_TOP/"
                       "n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin";
    if (!read_bin(path, 5, &pc)) GTEST_SKIP() << "real data not found at " << kReal;
    BeamLabels l = label_beams(pc, BeamMethod::Auto);
    EXPECT_EQ(l.method, BeamMethod::Ring);
    EXPECT_EQ(l.beams, 32);
    for (int64_t i = 0; i < pc.size(); ++i) ASSERT_EQ(l.ring[size_t(i)], 31 - pc.ring[size_t(i)]);
    DownsampleStats st;
    PointCloud out = downsample_beams(pc, l, 2, 1, &st);
    EXPECT_EQ(st.beams_kept, 16);
    EXPECT_NEAR(double(out.size()) / double(pc.size()), 0.5, 0.1);
    // nuScenes ring 0 (the lowest beam) is kept: rank 0 survives every ratio.
    int64_t lowest = 0;
    for (uint8_t r : pc.ring) lowest += r == 0;
    int64_t kept_lowest = 0;
    for (uint8_t r : out.ring) kept_lowest += r == 15;
    EXPECT_EQ(kept_lowest, lowest);
    EXPECT_THROW(downsample_to(pc, 24, false), Error);  // 32 is not a multiple of 24
}

TEST(Beams, InMemoryTimingPerKittiScan) {
    PointCloud pc;
    if (!read_bin(kitti_scan(2), 4, &pc)) GTEST_SKIP() << "real data not found at " << kReal;
    for (bool halve : {false, true}) {
        const int reps = 20;
        auto t0 = std::chrono::steady_clock::now();
        int64_t kept = 0;
        for (int r = 0; r < reps; ++r) kept += downsample_to(pc, 16, halve).size();
        double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / reps;
        std::printf("[ timing ] scan label + downsample to 16%s of %lld points: %.2f ms (kept %lld)\n",
                    halve ? "*" : "", (long long)pc.size(), ms, (long long)(kept / reps));
        EXPECT_GT(kept, 0);
    }
}

TEST(Beams, HalvingMatchesTheAzimuthDefinitionOfTheReference) {
    PointCloud pc;
    if (!read_bin(kitti_scan(3), 4, &pc)) GTEST_SKIP() << "real data not found at " << kReal;
    BeamLabels l = label_beams(pc, BeamMethod::Scan);
    // Reference (docs/method.md): phi = acos(x / rho), 360 - phi when asin(y / rho) < 0;
    // per kept beam, stable sort by phi and keep positions 0, 2, 4, ...
    std::vector<std::vector<std::pair<double, int64_t>>> per(64);
    for (int64_t i = 0; i < pc.size(); ++i) {
        if ((63 - l.ring[size_t(i)]) % 2) continue;
        const float* p = pc.point(i);
        double rho = std::hypot(double(p[0]), double(p[1]));
        double phi = std::acos(p[0] / rho) * 180 / M_PI;
        if (std::asin(p[1] / rho) < 0) phi = 360 - phi;
        if (phi == 360) phi = 0;
        per[l.ring[size_t(i)]].emplace_back(phi, i);
    }
    std::vector<int64_t> expect;
    for (auto& b : per) {
        std::stable_sort(b.begin(), b.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        for (size_t k = 0; k < b.size(); k += 2) expect.push_back(b[k].second);
    }
    std::sort(expect.begin(), expect.end());
    PointCloud out = downsample_beams(pc, l, 2, 2);
    ASSERT_EQ(out.size(), int64_t(expect.size()));
    for (size_t k = 0; k < expect.size(); ++k)
        ASSERT_EQ(std::memcmp(out.point(int64_t(k)), pc.point(expect[k]), 16), 0) << "kept point " << k;
}
