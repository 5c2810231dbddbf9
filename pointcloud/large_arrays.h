#pragma once
// Large working arrays of the reduction (pointcloud/reduction.cpp) and its kd-tree: vectors that
// resize without initialising, and transparent huge pages for them. Both are about the pages of
// arrays of hundreds of megabytes read at random: on this project's virtual machines a fresh
// page is a fault in the host, and a random read a TLB miss.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace pf::pointcloud {

/// std::allocator, but value-initialisation (resize(n), vector(n)) default-initialises: the
/// elements of trivially constructible types are left as they are, and their pages untouched
/// until written (by the threads that fill them, instead of one zeroing pass first: the
/// reduction's 160 MB of candidate, ring and reverse-ring rows at 10^6 points took 0.3 s to
/// zero on one thread).
template <typename T>
struct DefaultInitAllocator : std::allocator<T> {
  using std::allocator<T>::allocator;
  template <typename U>
  struct rebind {
    using other = DefaultInitAllocator<U>;
  };
  template <typename U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

/// A vector of T whose resize() does not initialise trivially constructible elements.
template <typename T>
using UninitializedVector = std::vector<T, DefaultInitAllocator<T>>;

/// Asks the kernel to back the whole 2 MiB pages inside [data, data + bytes) with transparent
/// huge pages (Linux with THP in "madvise" or "always" mode; elsewhere, or if refused, nothing
/// changes): call it before the memory is first written. Only advice: results never depend on
/// it. Why: the reduction writes some 400 MB at 10^6 points and then reads it at random; with
/// 4 KiB pages every first write is a fault (on a virtual machine, one in the host too) and
/// nearly every random read a TLB miss. `pointfan reduce --keep 0.1` on 10^6 points sampled
/// from bunny00.off, alternating with the build before (which zeroed its arrays, on 4 KiB
/// pages): neighbourhoods 1.55 -> 1.34 s, whole command 11.84-12.03 -> 11.56-11.73 s, the same
/// output. (With glibc's malloc advising every large block, GLIBC_TUNABLES=
/// glibc.malloc.hugetlb=1, about 0.2 s more: the input, Morton keys and tree ids besides.)
inline void adviseHugePages(const void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
  const std::uintptr_t first = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t begin = (first + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t end = (first + bytes) & ~(kHuge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

/// v.reserve(n) with huge pages advised for the new block (adviseHugePages): then assign,
/// resize or push_back up to n elements writes the pages first.
template <typename Vector>
void reserveHuge(Vector& v, std::size_t n) {
  if (n <= v.capacity()) return;
  v.reserve(n);
  adviseHugePages(v.data(), n * sizeof(typename Vector::value_type));
}

}  // namespace pf::pointcloud
