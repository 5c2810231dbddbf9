// Large allocations of the pointfan programs on transparent huge pages, where they pay.
//
// Why: on a virtual machine with transparent huge pages on request only (`madvise` in
// /sys/kernel/mm/transparent_hugepage/enabled) every first touch of a 4 KiB page can be a
// costly fault: on the PVM guests of 2026-12-15 faults were a tenth of the CPU time of
// `pointfan fans` on 10^6 points (perf: pvm_irq_enable under exc_page_fault), and asking for
// huge pages took the command from 2.97 to 2.5 s. On a guest whose kernel reports its free
// pages to the host (the Firecracker VMs of 2026-12-21, see pf::allocator::freePageReporting
// in huge_pages.h) it is the other way round: a huge page's first touch is the slow one, and
// the hint took `pointfan fans` on 10^6 bunny points from 2.53-2.70 s to 3.70-4.89 s and the
// neighbourhood phase of `pointfan reduce --keep 0.1` from 1.40 to 4.30-4.39 s (alternating,
// POINTFAN_ALLOCATOR=system / huge-pages; perf: clear_page_erms under
// do_huge_pmd_anonymous_page, 63 % of a reduce that deletes nothing). On the same kind of VM on
// 2026-12-22 it was the other way round again: 4 KiB first touches the slow ones (a C probe:
// 400 MiB in 0.84-0.86 s against 0.04-0.59 s on huge pages) and the whole `pointfan reduce
// --keep 0.1` on 10^6 points 10.43-10.51 s with plain malloc, 9.87-9.90 s with the hint. So each
// process measures, once, at its first block of 4 MiB or more (pf::allocator::hugePagesPay: two
// fresh 2 MiB blocks of each kind written, a few milliseconds), and where huge pages pay the
// global operator new asks for 2 MiB alignment and huge pages on every block of 4 MiB or more;
// smaller blocks, and every block where the hint would cost, are plain malloc. Everything is
// malloc'd memory that the standard operator delete (free) returns. Only the programs and the
// benchmarks that give the issues' figures carry this, not the libraries; the sanitizer builds keep
// their own allocator. (Keeping freed large blocks for reuse, to spare the kernel's zero-filling of
// fresh pages, was tried: it halved clear_page_erms in `pointfan csg` on two 500,000-point clouds
// but not the wall time, within the +-10 % of this machine, so it was left out.)
//
// POINTFAN_ALLOCATOR=system in the environment makes every block plain malloc (no 2 MiB
// alignment, no huge-page hint), as in a program without this file; POINTFAN_ALLOCATOR=huge-pages
// gives the hint whatever the measurement says. Comparisons with an external program that
// cannot link this file (CloudCompare in bench/fans/run.py) run ours with "system", to give
// both processes the same allocator. The variable is read at every block of 4 MiB or more (a
// getenv beside a 4 MiB allocation costs nothing measurable), so a program may also set it for
// itself; the machine's default is decided once a process.

// GCC names its sanitizers by macros, clang by __has_feature.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PF_SANITIZED_BUILD 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define PF_SANITIZED_BUILD 1
#endif
#endif

#if !defined(PF_SANITIZED_BUILD) && defined(__linux__)

#include "huge_pages.h"

#include <sys/mman.h>

// free() is the right partner here: these operators allocate with malloc/aligned_alloc.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include <cstdlib>
#include <new>

namespace {

constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kLarge = std::size_t(4) << 20;

void* allocate(std::size_t size) {
  if (size < kLarge || !pf::allocator::hugePages()) return std::malloc(size == 0 ? 1 : size);
  const std::size_t rounded = (size + kHugePage - 1) / kHugePage * kHugePage;
  void* p = std::aligned_alloc(kHugePage, rounded);
  if (p != nullptr) madvise(p, rounded, MADV_HUGEPAGE);  // a hint: failure changes nothing
  return p;
}

}  // namespace

void* operator new(std::size_t size) {
  if (void* p = allocate(size)) return p;
  throw std::bad_alloc();
}

void* operator new[](std::size_t size) {
  if (void* p = allocate(size)) return p;
  throw std::bad_alloc();
}

void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

#endif
