// A caching allocator for tensor storage: 64-byte aligned blocks kept in per-size free lists
// instead of being returned to the OS, so repeated forward/backward passes do not pay for fresh
// mmap pages (docs/performance.md: 25-50 ms of page faults per 18 MB tensor with plain malloc).
// Blocks >= 2 MiB are also advised as huge pages. Thread-safe; allocator_stats() feeds benchmarks.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>

namespace lsf {

std::shared_ptr<uint8_t> allocate_storage(size_t bytes);

struct AllocatorStats {
    size_t bytes_in_use = 0;   // held by live tensors
    size_t peak_in_use = 0;    // maximum of bytes_in_use since the last reset
    size_t bytes_cached = 0;   // free blocks kept for reuse
};
AllocatorStats allocator_stats();
void allocator_reset_peak();
void allocator_release_cache();  // return cached blocks to the OS

}  // namespace lsf
