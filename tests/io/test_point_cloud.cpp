// Point-cloud readers and writers: raw .bin, nuScenes .pcd.bin (real sweep), PCD and PLY in
// both encodings; exact round trips, field mapping, and errors naming the file and offset/line.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "lib/core/check.h"
#include "lib/io/point_cloud.h"
#include "tests/io/io_test_util.h"

using namespace lsf;
using lsf::test::error_of;
using lsf::test::ScratchDir;

static PointCloud random_cloud(int64_t n, int dim, bool ring, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-80.f, 80.f);
    PointCloud pc;
    pc.dim = dim;
    pc.data.resize(size_t(n * dim));
    for (float& v : pc.data) v = u(rng);
    if (ring) {
        pc.ring.resize(size_t(n));
        for (auto& r : pc.ring) r = uint8_t(rng() % 64);
    }
    return pc;
}

static void expect_same(const PointCloud& a, const PointCloud& b) {
    ASSERT_EQ(a.dim, b.dim);
    ASSERT_EQ(a.data.size(), b.data.size());
    EXPECT_EQ(0, std::memcmp(a.data.data(), b.data.data(), a.data.size() * 4)) << "float data differ";
    EXPECT_EQ(a.ring, b.ring);
}

static std::string floats(const std::vector<float>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4);
}

TEST(PointsBin, RoundTripDims4And6) {
    ScratchDir d;
    for (int dim : {4, 6}) {
        PointCloud pc = random_cloud(1000, dim, false, 7 + uint64_t(dim));
        write_points_bin(d / "a.bin", pc);
        EXPECT_EQ(std::filesystem::file_size(d / "a.bin"), 1000u * 4u * unsigned(dim));
        expect_same(pc, read_points_bin(d / "a.bin", dim));
    }
    EXPECT_FALSE(std::filesystem::exists(d / ("a.bin.tmp." + std::to_string(getpid()))));
}

TEST(PointsBin, ErrorsNameFileAndOffset) {
    ScratchDir d;
    lsf::test::write_raw(d / "empty.bin", "");
    EXPECT_NE(error_of([&] { read_points_bin(d / "empty.bin", 4); }).find("empty.bin: empty point file"),
              std::string::npos);
    lsf::test::write_raw(d / "trunc.bin", std::string(16 * 3 + 5, '\0'));
    std::string e = error_of([&] { read_points_bin(d / "trunc.bin", 4); });
    EXPECT_NE(e.find("trunc.bin: size 53 bytes is not a multiple of the point size 16"), std::string::npos) << e;
    EXPECT_NE(e.find("after byte 48"), std::string::npos) << e;
    std::vector<float> v(8, 1.f);
    v[6] = std::numeric_limits<float>::quiet_NaN();
    lsf::test::write_raw(d / "nan.bin", floats(v));
    e = error_of([&] { read_points_bin(d / "nan.bin", 4); });
    EXPECT_NE(e.find("nan.bin: non-finite value at byte offset 24 (point 1, column 2)"), std::string::npos) << e;
    v[6] = std::numeric_limits<float>::infinity();
    lsf::test::write_raw(d / "inf.bin", floats(v));
    EXPECT_NE(error_of([&] { read_points_bin(d / "inf.bin", 4); }).find("byte offset 24"), std::string::npos);
    EXPECT_NE(error_of([&] { read_points_bin(d / "missing.bin", 4); }).find("missing.bin: cannot open"),
              std::string::npos);
}

TEST(PointsBin, DimensionComesFromTheCaller) {
    // 80 bytes = 5 points of 4 floats = 4 points of 5 floats: both reads succeed with the given dim.
    ScratchDir d;
    lsf::test::write_raw(d / "x.bin", floats(std::vector<float>(20, 0.5f)));
    EXPECT_EQ(read_points_bin(d / "x.bin", 4).size(), 5);
    EXPECT_EQ(read_points_bin(d / "x.bin", 5).size(), 4);
    EXPECT_EQ(read_point_cloud(d / "x.bin").size(), 5);  // .bin -> KITTI, 4 floats
    EXPECT_THROW(read_point_cloud(d / "x.bin", PointFormat::RawBin), Error);  // raw needs a dim
    EXPECT_EQ(read_point_cloud(d / "x.bin", PointFormat::RawBin, 5).size(), 4);
}

TEST(NuscenesBin, RealSweepHas34688PointsAnd32Rings) {
    std::string path = lsf::test::real_dir(
        "nuscenes_mmdet3d_demo/samples/LIDAR_TOP/n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin");
    LSF_REQUIRE_REAL(path);
    ASSERT_EQ(std::filesystem::file_size(path), 693760u);
    PointCloud pc = read_point_cloud(path);  // *.pcd.bin -> nuScenes, 5 floats
    EXPECT_EQ(pc.size(), 693760 / 20);
    EXPECT_EQ(pc.size(), 34688);
    EXPECT_EQ(pc.dim, 4);
    ASSERT_EQ(pc.ring.size(), 34688u);
    std::vector<int> per_ring(256, 0);
    for (uint8_t r : pc.ring) per_ring[r] += 1;
    for (int r = 0; r < 32; ++r) EXPECT_EQ(per_ring[size_t(r)], 1084) << "ring " << r;  // 32 x 1084 = 34688
    for (int r = 32; r < 256; ++r) EXPECT_EQ(per_ring[size_t(r)], 0) << "ring " << r;
    // Ring 0 is the lowest beam: median elevation rises with the ring, -30.6 deg (ring 0) to +10.6 (ring 31).
    std::vector<std::vector<double>> el(32);
    float imax = 0;
    for (int64_t i = 0; i < pc.size(); ++i) {
        const float* p = pc.point(i);
        imax = std::max(imax, p[3]);
        el[pc.ring[size_t(i)]].push_back(std::atan2(p[2], std::hypot(p[0], p[1])) * 180 / M_PI);
    }
    std::vector<double> median(32);
    for (int r = 0; r < 32; ++r) {
        auto& v = el[size_t(r)];
        std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
        median[size_t(r)] = v[v.size() / 2];
        if (r > 0) EXPECT_GT(median[size_t(r)], median[size_t(r - 1)] + 1.0) << "ring " << r;
    }
    EXPECT_NEAR(median[0], -30.6, 0.2);
    EXPECT_NEAR(median[31], 10.6, 0.2);
    EXPECT_GT(imax, 1.0f);  // intensity 0..255, not rescaled
    // Written back, the file is byte-identical.
    ScratchDir d;
    write_nuscenes_bin(d / "s.pcd.bin", pc);
    EXPECT_EQ(lsf::test::read_raw(d / "s.pcd.bin"), lsf::test::read_raw(path));
}

TEST(NuscenesBin, RejectsNonIntegerRing) {
    ScratchDir d;
    std::vector<float> v = {1, 2, 3, 4, 5, 1, 2, 3, 4, 2.5f};
    lsf::test::write_raw(d / "r.pcd.bin", floats(v));
    std::string e = error_of([&] { read_nuscenes_bin(d / "r.pcd.bin"); });
    EXPECT_NE(e.find("r.pcd.bin: ring 2.5 of point 1 (byte offset 36)"), std::string::npos) << e;
}

TEST(Pcd, RoundTripAsciiAndBinaryWithAndWithoutRing) {
    ScratchDir d;
    for (bool ring : {false, true})
        for (bool binary : {false, true}) {
            PointCloud pc = random_cloud(500, 4, ring, 11);
            write_pcd(d / "a.pcd", pc, binary);
            expect_same(pc, read_pcd(d / "a.pcd"));
            expect_same(pc, read_point_cloud(d / "a.pcd"));
        }
}

TEST(Pcd, MapsFieldsByNameAndDropsNaNPoints) {
    // Velodyne-ROS style record: x y z (F4) intensity (U1) padding _ (3 bytes) ring (U2) time (F4).
    std::string h =
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity _ ring time\nSIZE 4 4 4 1 1 2 4\nTYPE F F F U U U F\n"
        "COUNT 1 1 1 1 3 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA binary\n";
    std::string body;
    auto rec = [&](float x, float y, float z, uint8_t in, uint16_t ring, float t) {
        body.append(reinterpret_cast<char*>(&x), 4);
        body.append(reinterpret_cast<char*>(&y), 4);
        body.append(reinterpret_cast<char*>(&z), 4);
        body += char(in);
        body += std::string(3, '\x7f');
        body.append(reinterpret_cast<char*>(&ring), 2);
        body.append(reinterpret_cast<char*>(&t), 4);
    };
    rec(1.5f, -2.f, 0.25f, 200, 7, 0.1f);
    rec(std::nanf(""), 0, 0, 0, 3, 0.2f);  // organised-cloud hole: dropped
    rec(-3.f, 4.f, 5.f, 17, 31, 0.3f);
    PointCloud pc = parse_pcd(reinterpret_cast<const uint8_t*>((h + body).data()), h.size() + body.size(), "t.pcd");
    ASSERT_EQ(pc.size(), 2);
    EXPECT_EQ(pc.data, (std::vector<float>{1.5f, -2.f, 0.25f, 200.f, -3.f, 4.f, 5.f, 17.f}));
    EXPECT_EQ(pc.ring, (std::vector<uint8_t>{7, 31}));

    // ASCII without intensity: intensity = 0.
    std::string a = "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
                    "1 2 3\n4 5 6\n";
    pc = parse_pcd(reinterpret_cast<const uint8_t*>(a.data()), a.size(), "a.pcd");
    EXPECT_EQ(pc.data, (std::vector<float>{1, 2, 3, 0, 4, 5, 6, 0}));
    EXPECT_FALSE(pc.has_ring());
}

static std::string pcd_error(const std::string& text) {
    return error_of([&] { parse_pcd(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "bad.pcd"); });
}

TEST(Pcd, MalformedFilesNameLineOrOffset) {
    const std::string head = "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
                             "WIDTH 2\nHEIGHT 1\nPOINTS 2\n";
    EXPECT_NE(pcd_error(head + "DATA ascii\n1 2 3 4\n5 6 7\n").find("bad.pcd:11: 3 values, expected 4"),
              std::string::npos);
    EXPECT_NE(pcd_error(head + "DATA ascii\n1 2 3 4\n").find("bad.pcd: truncated: 1 of 2 points"), std::string::npos);
    EXPECT_NE(pcd_error(head + "DATA ascii\n1 2 3 4\n5 six 7 8\n").find("bad.pcd:11: bad number 'six' for y"),
              std::string::npos);
    std::string e = pcd_error(head + "DATA binary\n" + std::string(20, '\0'));
    EXPECT_NE(e.find("truncated: 2 points x 16 bytes need 32 bytes of data from byte offset " +
                     std::to_string(head.size() + 12) + ", the file has 20"),
              std::string::npos)
        << e;
    EXPECT_NE(pcd_error(head + "DATA binary_compressed\n").find("binary_compressed (LZF) is not supported"),
              std::string::npos);
    EXPECT_NE(pcd_error(head).find("without a DATA line"), std::string::npos);
    EXPECT_NE(pcd_error("FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2\n").find("no field 'z'"),
              std::string::npos);
    EXPECT_NE(pcd_error("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n").find("differ in length"),
              std::string::npos);
    EXPECT_NE(pcd_error("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\nDATA ascii\n").find("empty"),
              std::string::npos);
    EXPECT_NE(pcd_error("FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n").find("unsupported TYPE"),
              std::string::npos);
    EXPECT_NE(pcd_error("BOGUS 1\n").find("bad.pcd:1: unknown PCD header keyword 'BOGUS'"), std::string::npos);
    EXPECT_NE(pcd_error(head + "DATA ascii\nnan nan nan 1\nnan 1 1 1\n").find("all 2 points have non-finite"),
              std::string::npos);
    EXPECT_NE(pcd_error(head + "DATA ascii\n1 2 3 nan\n1 1 1 1\n").find("bad.pcd:10: non-finite intensity"),
              std::string::npos);
    EXPECT_NE(pcd_error(head + "DATA ascii\n1 2 3 4\n1 1 1 1\n9 9 9 9\n").find("unexpected data after"),
              std::string::npos);
}

TEST(Ply, RoundTripAsciiAndBinaryWithEdges) {
    ScratchDir d;
    for (bool ring : {false, true})
        for (bool binary : {false, true}) {
            PointCloud pc = random_cloud(300, 4, ring, 5);
            write_ply(d / "a.ply", pc, binary, {{0, 1}, {1, 2}, {299, 0}});
            expect_same(pc, read_ply(d / "a.ply"));
            expect_same(pc, read_point_cloud(d / "a.ply"));
        }
    std::string text = lsf::test::read_raw(d / "a.ply");
    EXPECT_NE(text.find("element edge 3\nproperty int vertex1\nproperty int vertex2\n"), std::string::npos);
}

TEST(Ply, PointsWithBoxEdges) {
    ScratchDir d;
    PointCloud pc = random_cloud(10, 4, false, 3);
    Box3D b;
    b.x = 10;
    b.l = 4;
    b.w = 2;
    b.h = 1.5;
    write_ply_with_boxes(d / "b.ply", pc, {b, b}, false);
    PointCloud back = read_ply(d / "b.ply");
    ASSERT_EQ(back.size(), 10 + 16);
    EXPECT_EQ(std::vector<float>(back.data.begin(), back.data.begin() + 40), pc.data);
    // First corner of the first box: (+l/2, +w/2, -h/2) around the centre (OpenPCDet order).
    EXPECT_EQ(std::vector<float>(back.point(10), back.point(10) + 4), (std::vector<float>{12, 1, -0.75f, 0}));
    std::string text = lsf::test::read_raw(d / "b.ply");
    EXPECT_NE(text.find("element edge 24\n"), std::string::npos);
    EXPECT_NE(text.find("\n10 11\n11 12\n12 13\n13 10\n"), std::string::npos);  // bottom face of box 0
}

TEST(Ply, ReadsOtherScalarTypesAndIgnoresLaterElements) {
    std::string t = "ply\nformat ascii 1.0\ncomment x\nelement vertex 2\nproperty double x\nproperty double y\n"
                    "property double z\nproperty uchar red\nproperty float intensity\nelement face 1\n"
                    "property list uchar int vertex_indices\nend_header\n1 2 3 255 0.5\n4 5 6 0 0.25\n3 0 1 1\n";
    PointCloud pc = parse_ply(reinterpret_cast<const uint8_t*>(t.data()), t.size(), "t.ply");
    EXPECT_EQ(pc.data, (std::vector<float>{1, 2, 3, 0.5f, 4, 5, 6, 0.25f}));
}

static std::string ply_error(const std::string& text) {
    return error_of([&] { parse_ply(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "bad.ply"); });
}

TEST(Ply, MalformedFilesNameLineOrOffset) {
    const std::string head = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                             "property float z\nend_header\n";
    EXPECT_NE(ply_error("PLY\n").find("bad.ply:1: not a PLY file"), std::string::npos);
    EXPECT_NE(ply_error(head + "1 2 3\n4 5\n").find("bad.ply:9: 2 values, expected 3"), std::string::npos);
    EXPECT_NE(ply_error(head + "1 2 3\n").find("truncated: 1 of 2 vertices"), std::string::npos);
    std::string bin = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                      "property float z\nend_header\n";
    EXPECT_NE(ply_error(bin + std::string(13, '\0')).find("need 24 bytes from byte offset"), std::string::npos);
    EXPECT_NE(ply_error("ply\nformat binary_big_endian 1.0\n").find("unsupported PLY format"), std::string::npos);
    EXPECT_NE(ply_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n")
                  .find("no property 'y'"),
              std::string::npos);
    EXPECT_NE(ply_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\n").find("bad.ply:4: unknown PLY type"),
              std::string::npos);
    EXPECT_NE(ply_error("ply\nformat ascii 1.0\nelement vertex 1\n").find("without end_header"), std::string::npos);
}
