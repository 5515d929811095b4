// An allocator that asks Linux for transparent huge pages (2 MiB) on large blocks.
//
// Why: Debian's kernel gives huge pages only where a program asks for them (transparent_hugepage = madvise).
// The solver's per-particle arrays that its loops reach through the neighbour list (the partner records, the
// implicit solve's vectors) span tens of MiB on the Kato flume, and their fluid entries lie scattered among
// the walls', so with 4 KiB pages nearly every access is a TLB miss: the phase that writes the records took
// 3.1-4.0 ms of a 45 ms step, 2.5-3.0 ms with huge pages (docs/performance-log.md, session 9). Blocks under
// 2 MiB, and systems without MADV_HUGEPAGE, get ordinary memory.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace snowsph {

template <class T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr std::size_t kHuge = std::size_t{2} << 20;

  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}

  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kHuge) return static_cast<T*>(::operator new(bytes, std::align_val_t{alignment()}));
    const std::size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
    void* p = std::aligned_alloc(kHuge, rounded);
    if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p, rounded, MADV_HUGEPAGE);  // advice only: on failure the pages are ordinary
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) {
    if (n * sizeof(T) < kHuge) ::operator delete(p, std::align_val_t{alignment()});
    else std::free(p);
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }

 private:
  static constexpr std::size_t alignment() { return alignof(T) > 64 ? alignof(T) : 64; }
};

template <class T>
using HugeVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace snowsph
