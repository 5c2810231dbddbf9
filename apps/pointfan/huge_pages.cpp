// Large allocations of the pointfan programs on transparent huge pages.
//
// Why: on this kind of machine (a virtual machine with transparent huge pages on request only,
// `madvise` in /sys/kernel/mm/transparent_hugepage/enabled) every first touch of a 4 KiB page
// is a costly fault: faults were a tenth of the CPU time of `pointfan fans` on 10^6 points
// (perf: pvm_irq_enable under exc_page_fault, in the zero-filling of the triangle and
// neighbourhood arrays), and asking for huge pages took the whole command from 2.97 to 2.5 s
// (glibc's tunable glibc.malloc.hugetlb=1 measured the same). So the global operator new asks
// for 2 MiB alignment and huge pages on every block of 4 MiB or more; smaller blocks are plain
// malloc. Everything is still malloc'd memory that the standard operator delete (free) returns.
// Only the programs and the benchmarks that give the issues' figures carry this, not the
// libraries; the sanitizer builds keep their own allocator. (Keeping freed large blocks for
// reuse, to spare the kernel's zero-filling of fresh pages, was tried: it halved
// clear_page_erms in `pointfan csg` on two 500,000-point clouds but not the wall time, within
// the +-10 % of this machine, so it was left out.)
//
// POINTFAN_ALLOCATOR=system in the environment turns this off for the process: every block,
// large or small, is then plain malloc (no 2 MiB alignment, no huge-page hint), as in a program
// without this file. Comparisons with an external program that cannot link this file
// (CloudCompare in bench/fans/run.py) run ours so, to give both processes the same allocator.
// Unset, or any other value, keeps the huge pages (the default). The variable is read at every
// block of 4 MiB or more (a getenv beside a 4 MiB allocation costs nothing measurable), so a
// program may also set it for itself.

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

#include <sys/mman.h>

// free() is the right partner here: these operators allocate with malloc/aligned_alloc.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include <cstdlib>
#include <cstring>
#include <new>

namespace {

constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kLarge = std::size_t(4) << 20;

bool systemAllocator() {
  const char* value = std::getenv("POINTFAN_ALLOCATOR");
  return value != nullptr && std::strcmp(value, "system") == 0;
}

void* allocate(std::size_t size) {
  if (size < kLarge || systemAllocator()) return std::malloc(size == 0 ? 1 : size);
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
