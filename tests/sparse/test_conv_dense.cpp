// Sparse convolution vs a naive dense conv3d on the densified grid (spconv's testSpConv3d):
// SubMConv3d, SparseConv3d and SparseInverseConv3d, output, input gradient and weight gradient,
// over channel counts 1..64, densities 1..30 %, batch 1 and 2, odd grids, strides and paddings.
// Also: fast kernel maps vs the reference builders, and fast kernels vs the reference kernels.
#include <gtest/gtest.h>

#include <set>

#include "lib/sparse/conv_kernels.h"
#include "tests/sparse/dense_reference.h"

namespace lsf::sparse {
namespace {
using namespace lsf::sparse::testing;

enum class Kind { subm, conv, inverse };

struct Case {
    Kind kind;
    GridShape shape;
    double density;
    int cin, cout;
    ConvGeometry geom;
};

std::vector<double> to_double(const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); }

std::vector<double> at_sites(const std::vector<double>& dense, const std::vector<int32_t>& coords, int C,
                             const GridShape& s) {
    std::vector<double> r;
    for (size_t i = 0; i < coords.size() / 4; ++i)
        for (int c = 0; c < C; ++c) r.push_back(dense[size_t(dense_index(s, &coords[4 * i])) * C + c]);
    return r;
}

std::vector<double> transpose_w(const std::vector<double>& w, int K, int a, int b) {  // (K,a,b)->(K,b,a)
    std::vector<double> t(w.size());
    for (int k = 0; k < K; ++k)
        for (int i = 0; i < a; ++i)
            for (int j = 0; j < b; ++j) t[(size_t(k) * b + j) * a + i] = w[(size_t(k) * a + i) * b + j];
    return t;
}

void run_case(const Case& c, uint32_t seed) {
    SCOPED_TRACE(::testing::Message() << "kind " << int(c.kind) << " B" << c.shape.batch << " grid " << c.shape.d
                                      << "x" << c.shape.h << "x" << c.shape.w << " density " << c.density << " C "
                                      << c.cin << "->" << c.cout << " k " << c.geom.ksize[0] << c.geom.ksize[1]
                                      << c.geom.ksize[2] << " s " << c.geom.stride[0] << " p " << c.geom.pad[0]
                                      << c.geom.pad[1]);
    const SparseInput si = random_sites(c.shape, c.density, seed);
    const int K = c.geom.volume();
    ConvGeometry g = c.geom;
    GridShape os = c.shape;
    KernelMap map;
    std::vector<int32_t> out_coords;
    if (c.kind == Kind::subm) {
        g.stride = {1, 1, 1};
        g.pad = {g.ksize[0] / 2, g.ksize[1] / 2, g.ksize[2] / 2};
        map = kernel_map_subm(si.coords.data(), si.n, si.shape, g.ksize);
        out_coords = si.coords;
    } else {
        os = conv_output_shape(c.shape, g);
        map = kernel_map_conv(si.coords.data(), si.n, si.shape, g, &out_coords);
    }
    const bool inv = c.kind == Kind::inverse;
    const PairView v = pair_view(map, inv);
    // Rows and sites of the op's input (a) and output (b).
    const std::vector<int32_t>& a_coords = inv ? out_coords : si.coords;
    const std::vector<int32_t>& b_coords = inv ? si.coords : out_coords;
    const GridShape as = inv ? os : c.shape, bs = inv ? c.shape : os;
    const int64_t na = int64_t(a_coords.size() / 4), nb = int64_t(b_coords.size() / 4);
    ASSERT_EQ(v.n_in, na);
    ASSERT_EQ(v.n_out, nb);
    auto x = random_values<float>(size_t(na) * c.cin, seed + 1);
    auto w = random_values<float>(size_t(K) * c.cin * c.cout, seed + 2);
    auto gy = random_values<float>(size_t(nb) * c.cout, seed + 3);
    std::vector<float> y(size_t(nb) * c.cout), dx(size_t(na) * c.cin), dw(w.size());
    sconv_forward(x.data(), c.cin, w.data(), c.cout, v, y.data());
    sconv_backward_input(gy.data(), c.cout, w.data(), c.cin, v, dx.data());
    sconv_backward_weight(x.data(), c.cin, gy.data(), c.cout, v, dw.data());

    const auto xd = densify(to_double(x), a_coords, c.cin, as);
    const auto gd = densify(to_double(gy), b_coords, c.cout, bs);
    const auto wd = to_double(w);
    std::vector<double> y_ref, dx_ref, dw_ref;
    if (!inv) {
        auto yd = dense_conv(xd, as, c.cin, wd, c.cout, g, bs);
        y_ref = at_sites(yd, b_coords, c.cout, bs);
        if (c.kind == Kind::conv) {  // every dense site outside the output set must be exactly zero
            std::set<int64_t> active;
            for (int64_t i = 0; i < nb; ++i) active.insert(dense_index(bs, &b_coords[size_t(4 * i)]));
            for (int64_t s = 0; s < int64_t(yd.size() / c.cout); ++s)
                if (!active.count(s)) {
                    for (int co = 0; co < c.cout; ++co) ASSERT_EQ(yd[size_t(s) * c.cout + co], 0.0) << "site " << s;
                }
        }
        dx_ref = at_sites(dense_conv_transposed(gd, bs, c.cout, wd, c.cin, true, g, as), a_coords, c.cin, as);
        dw_ref = dense_conv_dw(xd, as, c.cin, gd, c.cout, g, bs);
    } else {  // inverse: y[i] += x[o] W[k] for i = o*s - p + k
        y_ref = at_sites(dense_conv_transposed(xd, as, c.cin, wd, c.cout, false, g, bs), b_coords, c.cout, bs);
        dx_ref = at_sites(dense_conv(gd, bs, c.cout, transpose_w(wd, K, c.cin, c.cout), c.cin, g, as), a_coords,
                          c.cin, as);
        dw_ref = transpose_w(dense_conv_dw(gd, bs, c.cout, xd, c.cin, g, as), K, c.cout, c.cin);
    }
    EXPECT_LT(rel_err(y, y_ref), 2e-5);
    EXPECT_LT(rel_err(dx, dx_ref), 2e-5);
    EXPECT_LT(rel_err(dw, dw_ref), 2e-5);
}

std::vector<Case> cases() {
    std::vector<Case> cs;
    const GridShape g1{1, 7, 9, 11}, g2{2, 5, 8, 9}, g3{1, 9, 6, 13};
    const ConvGeometry k3s1{{3, 3, 3}, {1, 1, 1}, {1, 1, 1}}, k3s2{{3, 3, 3}, {2, 2, 2}, {1, 1, 1}},
        k3s2p011{{3, 3, 3}, {2, 2, 2}, {0, 1, 1}}, k311{{3, 1, 1}, {2, 1, 1}, {0, 0, 0}},
        k3s2p0{{3, 3, 3}, {2, 2, 2}, {0, 0, 0}}, k3s3{{3, 3, 3}, {3, 2, 1}, {1, 0, 1}};
    const int ch[][2] = {{1, 1}, {4, 16}, {3, 17}, {16, 16}, {16, 32}, {32, 32}, {33, 15}, {64, 64}, {64, 128}};
    const double dens[] = {0.01, 0.1, 0.3};
    int i = 0;
    for (Kind kind : {Kind::subm, Kind::conv, Kind::inverse})
        for (const auto& cc : ch) {
            const double d = dens[i % 3];
            const GridShape& s = i % 3 == 0 ? g1 : i % 3 == 1 ? g2 : g3;
            const ConvGeometry* geoms[] = {&k3s1, &k3s2, &k3s2p011, &k311, &k3s2p0, &k3s3};
            const ConvGeometry& geo = kind == Kind::subm ? k3s1 : *geoms[1 + i % 5];
            cs.push_back({kind, s, d, cc[0], cc[1], geo});
            ++i;
        }
    // Every geometry with both batch sizes at a mid density and small channels.
    for (Kind kind : {Kind::conv, Kind::inverse})
        for (const ConvGeometry* geo : {&k3s2, &k3s2p011, &k311, &k3s2p0, &k3s3})
            for (const GridShape* s : {&g1, &g2}) cs.push_back({kind, *s, 0.2, 5, 7, *geo});
    cs.push_back({Kind::subm, g2, 0.3, 7, 5, {{1, 3, 5}, {1, 1, 1}, {0, 1, 2}}});
    cs.push_back({Kind::subm, g2, 0.3, 64, 64, k3s1});
    return cs;
}

TEST(SparseVsDense, AllCases) {
    uint32_t seed = 100;
    for (const Case& c : cases()) run_case(c, seed += 10);
}

// Output maps of the fast builders equal the reference builders (as pair sets per offset).
void expect_same_map(const KernelMap& a, const KernelMap& b) {
    ASSERT_EQ(a.kernel_volume, b.kernel_volume);
    ASSERT_EQ(a.n_in, b.n_in);
    ASSERT_EQ(a.n_out, b.n_out);
    ASSERT_EQ(a.identity_offset, b.identity_offset);
    for (int k = 0; k < a.kernel_volume; ++k) {
        ASSERT_EQ(a.count(k), b.count(k)) << "offset " << k;
        std::set<std::pair<int, int>> pa, pb;
        for (int64_t p = a.start[k]; p < a.start[k + 1]; ++p) pa.insert({a.in[p], a.out[p]});
        for (int64_t p = b.start[k]; p < b.start[k + 1]; ++p) pb.insert({b.in[p], b.out[p]});
        EXPECT_EQ(pa, pb) << "offset " << k;
        std::set<int> outs, ins;  // rows are distinct within an offset (the no-atomics invariant)
        for (auto& [i, o] : pa) {
            outs.insert(o);
            ins.insert(i);
        }
        EXPECT_EQ(outs.size(), pa.size());
        EXPECT_EQ(ins.size(), pa.size());
    }
}

TEST(KernelMap, FastEqualsReference) {
    for (double d : {0.02, 0.15, 0.4}) {
        SparseInput si = random_sites({2, 9, 12, 10}, d, 7);
        const KernelMap ref = kernel_map_subm_ref(si.coords.data(), si.n, si.shape, {3, 3, 3});
        expect_same_map(kernel_map_subm(si.coords.data(), si.n, si.shape, {3, 3, 3}), ref);
        expect_same_map(kernel_map_subm_hash(si.coords.data(), si.n, si.shape, {3, 3, 3}), ref);
        expect_same_map(kernel_map_subm(si.coords.data(), si.n, si.shape, {1, 3, 5}),
                        kernel_map_subm_ref(si.coords.data(), si.n, si.shape, {1, 3, 5}));
        for (ConvGeometry g : {ConvGeometry{{3, 3, 3}, {2, 2, 2}, {1, 1, 1}}, ConvGeometry{{3, 1, 1}, {2, 1, 1}, {0, 0, 0}},
                               ConvGeometry{{3, 3, 3}, {2, 2, 2}, {0, 1, 1}}}) {
            std::vector<int32_t> oa, ob;
            KernelMap a = kernel_map_conv(si.coords.data(), si.n, si.shape, g, &oa);
            KernelMap b = kernel_map_conv_ref(si.coords.data(), si.n, si.shape, g, &ob);
            EXPECT_EQ(oa, ob);
            expect_same_map(a, b);
        }
    }
}

TEST(ConvKernels, FastEqualsReference) {
    SparseInput si = random_sites({1, 11, 13, 12}, 0.12, 3);
    KernelMap m = kernel_map_subm(si.coords.data(), si.n, si.shape, {3, 3, 3});
    for (auto [cin, cout] : {std::pair{16, 16}, {19, 70}, {64, 64}, {2, 129}}) {
        PairView v = pair_view(m);
        auto x = random_values<float>(size_t(si.n) * cin, 1), w = random_values<float>(size_t(27) * cin * cout, 2);
        auto gy = random_values<float>(size_t(si.n) * cout, 3);
        std::vector<float> y(size_t(si.n) * cout), yr(y.size()), dx(x.size()), dxr(x.size()), dw(w.size()),
            dwr(w.size());
        sconv_forward(x.data(), cin, w.data(), cout, v, y.data());
        sconv_forward_ref(x.data(), cin, w.data(), cout, v, yr.data());
        sconv_backward_input(gy.data(), cout, w.data(), cin, v, dx.data());
        sconv_backward_input_ref(gy.data(), cout, w.data(), cin, v, dxr.data());
        sconv_backward_weight(x.data(), cin, gy.data(), cout, v, dw.data());
        sconv_backward_weight_ref(x.data(), cin, gy.data(), cout, v, dwr.data());
        EXPECT_LT(rel_err(y, yr), 1e-5) << cin << "->" << cout;
        EXPECT_LT(rel_err(dx, dxr), 1e-5) << cin << "->" << cout;
        EXPECT_LT(rel_err(dw, dwr), 1e-5) << cin << "->" << cout;
    }
}

}  // namespace
}  // namespace lsf::sparse
