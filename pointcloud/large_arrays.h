#pragma once
// Large working arrays of the reduction (pointcloud/reduction.cpp): vectors that resize without
// initialising. (Whether their pages are huge is the programs' allocator's decision:
// apps/pointfan/huge_pages.cpp.)

#include <cstddef>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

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

}  // namespace pf::pointcloud
