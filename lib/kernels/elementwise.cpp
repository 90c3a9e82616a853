// Broadcast planning for lib/kernels/elementwise.h.
#include "lib/kernels/elementwise.h"

#include "lib/core/check.h"

namespace lsf::kernels {

BroadcastPlan broadcast_plan(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
    BroadcastPlan p;
    size_t rank = std::max(a.size(), b.size());
    p.out_shape.assign(rank, 1);
    p.stride_a.assign(rank, 0);
    p.stride_b.assign(rank, 0);
    int64_t sa = 1, sb = 1;
    for (size_t k = 0; k < rank; ++k) {  // from the last axis
        size_t d = rank - 1 - k;
        int64_t da = k < a.size() ? a[a.size() - 1 - k] : 1;
        int64_t db = k < b.size() ? b[b.size() - 1 - k] : 1;
        LSF_CHECK(da == db || da == 1 || db == 1, "cannot broadcast shapes: axis %zu has %lld vs %lld", d,
                  (long long)da, (long long)db);
        p.out_shape[d] = std::max(da, db);
        if (da == 0 || db == 0) p.out_shape[d] = 0;
        p.stride_a[d] = da == 1 ? 0 : sa;
        p.stride_b[d] = db == 1 ? 0 : sb;
        sa *= da;
        sb *= db;
    }
    p.numel = 1;
    for (int64_t d : p.out_shape) p.numel *= d;
    p.same = (a == b);
    return p;
}

}  // namespace lsf::kernels
