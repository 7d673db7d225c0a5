// An allocator for the solver's large arrays (elements, links, per-link impulses) that asks
// the kernel for transparent huge pages.
//
// Refinement grows these arrays pass after pass; each new buffer is first touched page by
// page, and under a hypervisor a page fault is costly: on `cubes` (2 threads) the faults
// were a sixth of the wall time, 0.24 s of system time in a 1.3 s solve. With 2 MiB pages
// there are 512 times fewer. Linux only honours the advice for 2 MiB-aligned memory in the
// "madvise" (or "always") THP mode; elsewhere, or for small arrays, this is plain
// operator new.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace dirclust::detail {

template <class T>
struct LargeBufferAllocator {
    using value_type = T;
    /// Arrays at least this large get huge pages (smaller ones would round up to 2 MiB).
    static constexpr size_t kHugeThreshold = size_t(4) << 20;
    static constexpr size_t kHugePage = size_t(2) << 20;

    LargeBufferAllocator() = default;
    template <class U>
    LargeBufferAllocator(const LargeBufferAllocator<U>&) noexcept {}

    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (n > size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
        if (bytes < kHugeThreshold) return static_cast<T*>(::operator new(bytes));
        const size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
        void* p = std::aligned_alloc(kHugePage, rounded);
        if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
        madvise(p, rounded, MADV_HUGEPAGE);  // advice only: failure leaves normal pages
#endif
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t n) noexcept {
        if (n * sizeof(T) < kHugeThreshold) ::operator delete(p);
        else std::free(p);
    }
    template <class U>
    bool operator==(const LargeBufferAllocator<U>&) const noexcept { return true; }
    template <class U>
    bool operator!=(const LargeBufferAllocator<U>&) const noexcept { return false; }
};

}  // namespace dirclust::detail
