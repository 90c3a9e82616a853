// Caching allocator (see allocator.h). Sizes are rounded up to a size class (powers of two below
// 1 MiB, multiples of 2 MiB above, 2 MiB aligned), freed blocks go to the class's free list.
#include "lib/core/allocator.h"

#include <sys/mman.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <new>
#include <vector>

namespace lsf {
namespace {

struct Cache {
    std::mutex mu;
    std::map<size_t, std::vector<void*>> free_lists;  // size class -> free blocks
    AllocatorStats stats;
};

Cache& cache() {
    static Cache* c = new Cache();  // never destroyed: tensors may outlive static destructors
    return *c;
}

size_t size_class(size_t bytes) {
    if (bytes <= 64) return 64;
    const size_t mib = size_t(1) << 20, huge = size_t(2) << 20;
    if (bytes >= huge) return (bytes + huge - 1) / huge * huge;
    if (bytes >= mib) return huge;
    size_t c = 64;
    while (c < bytes) c <<= 1;
    return c;
}

void release(void* p, size_t cls) {
    Cache& c = cache();
    std::lock_guard<std::mutex> lock(c.mu);
    c.free_lists[cls].push_back(p);
    c.stats.bytes_in_use -= cls;
    c.stats.bytes_cached += cls;
}

}  // namespace

std::shared_ptr<uint8_t> allocate_storage(size_t bytes) {
    size_t cls = size_class(bytes);
    Cache& c = cache();
    void* p = nullptr;
    {
        std::lock_guard<std::mutex> lock(c.mu);
        auto it = c.free_lists.find(cls);
        if (it != c.free_lists.end() && !it->second.empty()) {
            p = it->second.back();
            it->second.pop_back();
            c.stats.bytes_cached -= cls;
        }
        c.stats.bytes_in_use += cls;
        if (c.stats.bytes_in_use > c.stats.peak_in_use) c.stats.peak_in_use = c.stats.bytes_in_use;
    }
    if (!p) {
        const size_t huge = size_t(2) << 20;
        p = std::aligned_alloc(cls >= huge ? huge : 64, cls);
        if (!p) {
            std::lock_guard<std::mutex> lock(c.mu);
            c.stats.bytes_in_use -= cls;
            throw std::bad_alloc();
        }
#ifdef MADV_HUGEPAGE
        if (cls >= huge) madvise(p, cls, MADV_HUGEPAGE);
#endif
    }
    return std::shared_ptr<uint8_t>(static_cast<uint8_t*>(p), [cls](uint8_t* q) { release(q, cls); });
}

AllocatorStats allocator_stats() {
    Cache& c = cache();
    std::lock_guard<std::mutex> lock(c.mu);
    return c.stats;
}

void allocator_reset_peak() {
    Cache& c = cache();
    std::lock_guard<std::mutex> lock(c.mu);
    c.stats.peak_in_use = c.stats.bytes_in_use;
}

void allocator_release_cache() {
    Cache& c = cache();
    std::lock_guard<std::mutex> lock(c.mu);
    for (auto& [cls, blocks] : c.free_lists)
        for (void* p : blocks) std::free(p);
    c.free_lists.clear();
    c.stats.bytes_cached = 0;
}

}  // namespace lsf
