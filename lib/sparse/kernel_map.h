// Kernel maps ("rulebooks", spconv's indice pairs): for each kernel offset k, the (input row,
// output row) pairs with out[o] += in[i] . W[k]. Follows spconv v1.2.1 src/spconv/indice.cc, but
// with sorted 64-bit keys (Minuet, docs/performance.md) instead of a serial robin map, SubM mirror
// symmetry (pairs[K-1-k] = swapped pairs[k]) and the SubM centre stored as an identity (one GEMM).
// Offset k = (kz*KH + ky)*KW + kx; strided conv reads input p = o*stride - pad + k per dimension
// (spconv's convention), SubM reads p = o + k - K/2. Pairs are in spatial (b, z, y, x) order of the
// output site (SubM offsets < K/2, strided) or input site (SubM mirrors): the same for any thread
// count, and gathers/scatters walk the grid coherently.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "lib/sparse/coord_hash.h"

namespace lsf::sparse {

using Int3 = std::array<int32_t, 3>;  // (z, y, x)

struct ConvGeometry {
    Int3 ksize{3, 3, 3};
    Int3 stride{1, 1, 1};
    Int3 pad{1, 1, 1};
    int volume() const { return ksize[0] * ksize[1] * ksize[2]; }
};

// Output size per dimension: floor((in + 2p - k)/s) + 1 (spconv get_conv_output_size).
GridShape conv_output_shape(const GridShape& in, const ConvGeometry& g);

struct KernelMap {
    int kernel_volume = 0;           // K
    int64_t n_in = 0, n_out = 0;     // rows of the input and output feature matrices
    int identity_offset = -1;        // SubM centre: pairs (i, i) for all i < n_in, not stored
    std::vector<int64_t> start;      // (K+1) pair ranges per offset into in/out
    std::vector<int32_t> in, out;    // (P) input row, output row

    int64_t count(int k) const {     // pairs at offset k (the identity counts n_in)
        return k == identity_offset ? n_in : start[k + 1] - start[k];
    }
    int64_t total_pairs() const;     // including the identity offset
    // The transposed map (SparseInverseConv3d): swaps in/out; identity stays identity.
    KernelMap transposed() const;
};

// Build timing split for the benchmark (seconds).
struct MapTiming {
    double hash = 0, query = 0, fill = 0;
};

// SubM map: output sites = input sites. coords (n, 4) int32 (b, z, y, x), unique, inside shape.
// Throws lsf::Error naming the offending row for out-of-range or duplicate coordinates.
KernelMap kernel_map_subm(const int32_t* coords, int64_t n, const GridShape& shape, const Int3& ksize,
                          MapTiming* timing = nullptr);

// Strided map: output sites = every site whose receptive field holds an active input, ordered by
// (b, z, y, x). Writes the output coordinates (n_out, 4) and returns the map. Range is checked here;
// uniqueness where a sparse tensor is created (check_coords), not again per layer.
KernelMap kernel_map_conv(const int32_t* coords, int64_t n, const GridShape& shape, const ConvGeometry& g,
                          std::vector<int32_t>* out_coords, MapTiming* timing = nullptr);

// The same SubM map through the parallel open-addressing hash (coord_hash.h): kept because the
// benchmark measures it against the sorted-key builder above (docs/sparse.md).
KernelMap kernel_map_subm_hash(const int32_t* coords, int64_t n, const GridShape& shape, const Int3& ksize);

// Reference builders: a serial loop with std::map lookups, same pair order as the fast ones.
KernelMap kernel_map_subm_ref(const int32_t* coords, int64_t n, const GridShape& shape, const Int3& ksize);
KernelMap kernel_map_conv_ref(const int32_t* coords, int64_t n, const GridShape& shape, const ConvGeometry& g,
                              std::vector<int32_t>* out_coords);

// Validate coordinates against a grid (range and uniqueness); throws naming the first bad row.
void check_coords(const int32_t* coords, int64_t n, const GridShape& shape);

}  // namespace lsf::sparse
