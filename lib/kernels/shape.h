// Raw kernels for shape and indexing ops: strided row copies (concat, slice), index_select,
// a deterministic scatter_add (destination buckets, no atomics) and gather with its adjoint.
// Tensors are seen as (outer, n, inner) around the indexed axis. Indices are validated by the
// caller (lib/ops/ops_shape.cpp). Every output element is written by one thread in a fixed order.
#pragma once
#include <cstdint>
#include <cstring>

namespace lsf::kernels {

// dst[r * dst_stride + dst_off + k] = src[r * src_stride + src_off + k] for r < rows, k < len.
template <class T>
void copy_rows(const T* src, int64_t src_stride, int64_t src_off, T* dst, int64_t dst_stride, int64_t dst_off,
               int64_t rows, int64_t len) {
#pragma omp parallel for schedule(static) if (rows * len > 65536)
    for (int64_t r = 0; r < rows; ++r)
        std::memcpy(dst + r * dst_stride + dst_off, src + r * src_stride + src_off, size_t(len) * sizeof(T));
}

// x (outer, n, inner) -> out (outer, K, inner): out[o, k, :] = x[o, index[k], :].
template <class T>
void index_select_mid(const T* x, const int64_t* index, T* out, int64_t outer, int64_t n, int64_t K, int64_t inner) {
#pragma omp parallel for schedule(static) if (outer * K * inner > 65536)
    for (int64_t r = 0; r < outer * K; ++r) {
        const int64_t o = r / K, k = r % K;
        std::memcpy(out + r * inner, x + (o * n + index[k]) * inner, size_t(inner) * sizeof(T));
    }
}

// Bucket the K source rows by destination: items[start[d] .. start[d+1]) are the k with
// index[k] == d, in increasing k (a stable counting sort). start has dim_size + 1 entries.
inline void build_buckets(const int64_t* index, int64_t K, int64_t dim_size, int64_t* start, int64_t* items) {
    for (int64_t d = 0; d <= dim_size; ++d) start[d] = 0;
    for (int64_t k = 0; k < K; ++k) ++start[index[k] + 1];
    for (int64_t d = 0; d < dim_size; ++d) start[d + 1] += start[d];
    for (int64_t k = 0; k < K; ++k) items[start[index[k]]++] = k;  // start[d] now ends bucket d
    for (int64_t d = dim_size; d > 0; --d) start[d] = start[d - 1];
    start[0] = 0;
}

// src (outer, K, inner) -> out (outer, dim_size, inner): out[o, d, :] = sum of src[o, k, :] over
// the bucket of d, summed in increasing k. Parallel over output rows: no atomics, deterministic.
template <class T>
void scatter_add_buckets(const T* src, const int64_t* start, const int64_t* items, T* out, int64_t outer, int64_t K,
                         int64_t dim_size, int64_t inner) {
#pragma omp parallel for schedule(static) if (outer * (K + dim_size) * inner > 65536)
    for (int64_t r = 0; r < outer * dim_size; ++r) {
        const int64_t o = r / dim_size, d = r % dim_size;
        T* q = out + r * inner;
        for (int64_t i = 0; i < inner; ++i) q[i] = T(0);
        for (int64_t b = start[d]; b < start[d + 1]; ++b) {
            const T* p = src + (o * K + items[b]) * inner;
            for (int64_t i = 0; i < inner; ++i) q[i] += p[i];
        }
    }
}

// Plain reference of scatter_add (serial, in source order): the oracle for scatter_add_buckets.
template <class T>
void scatter_add_ref(const T* src, const int64_t* index, T* out, int64_t outer, int64_t K, int64_t dim_size,
                     int64_t inner) {
    for (int64_t k = 0; k < outer * dim_size * inner; ++k) out[k] = T(0);
    for (int64_t o = 0; o < outer; ++o)
        for (int64_t k = 0; k < K; ++k)
            for (int64_t i = 0; i < inner; ++i) out[(o * dim_size + index[k]) * inner + i] += src[(o * K + k) * inner + i];
}

// x (outer, n, inner), index (outer, m, inner) -> out (outer, m, inner): out[o,j,i] = x[o, index[o,j,i], i].
template <class T>
void gather_mid(const T* x, const int64_t* index, T* out, int64_t outer, int64_t n, int64_t m, int64_t inner) {
#pragma omp parallel for schedule(static) if (outer * m * inner > 65536)
    for (int64_t r = 0; r < outer * m; ++r) {
        const int64_t o = r / m;
        for (int64_t i = 0; i < inner; ++i) out[r * inner + i] = x[(o * n + index[r * inner + i]) * inner + i];
    }
}

// Adjoint of gather_mid: dx (outer, n, inner) = 0, then dx[o, index[o,j,i], i] += g[o,j,i].
// Parallel over (o, i) columns, each summing its j in order: deterministic without atomics.
template <class T>
void gather_mid_backward(const T* g, const int64_t* index, T* dx, int64_t outer, int64_t n, int64_t m, int64_t inner) {
    for (int64_t k = 0; k < outer * n * inner; ++k) dx[k] = T(0);
#pragma omp parallel for schedule(static) if (outer * m * inner > 65536)
    for (int64_t c = 0; c < outer * inner; ++c) {
        const int64_t o = c / inner, i = c % inner;
        for (int64_t j = 0; j < m; ++j) {
            const int64_t at = (o * m + j) * inner + i;
            dx[(o * n + index[at]) * inner + i] += g[at];
        }
    }
}

}  // namespace lsf::kernels
