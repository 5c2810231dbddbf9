// Which allocator the programs' global operator new (huge_pages.cpp) uses for large blocks, and
// why; shared with the benchmarks, which name it in their JSON (bench/bench_report.h).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include <sys/mman.h>

namespace pf::allocator {

/// Whether this kernel hands the memory it frees back to its hypervisor (virtio-balloon free
/// page reporting: feature bit 5 of a device bound to the virtio_balloon driver). There the
/// first touch of a fresh page can be a fault in the host; whether a huge page or 4 KiB pages
/// pay more for it has differed from day to day (hugePagesPay), so the allocator no longer goes
/// by this. Reads sysfs with the C library only (no operator new).
inline bool freePageReporting() {
  char path[96];
  for (int device = 0; device < 64; ++device) {
    std::snprintf(path, sizeof path, "/sys/bus/virtio/drivers/virtio_balloon/virtio%d/features",
                  device);
    std::FILE* f = std::fopen(path, "r");
    if (f == nullptr) continue;
    char bits[80] = {};
    const std::size_t got = std::fread(bits, 1, sizeof bits - 1, f);
    std::fclose(f);
    if (got > 5 && bits[5] == '1') return true;
  }
  return false;
}

/// Seconds to write 2 MiB of fresh anonymous memory once, one byte per 4 KiB page: on one
/// transparent huge page (`huge`, MADV_HUGEPAGE on a 2 MiB-aligned range) or on 4 KiB pages
/// (MADV_NOHUGEPAGE); a large value when the mapping fails. mmap, madvise, munmap and
/// clock_gettime only (no operator new: this runs inside it).
inline double firstTouchSeconds(bool huge) {
  constexpr std::size_t kHuge = std::size_t(2) << 20;
  void* map = mmap(nullptr, 2 * kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (map == MAP_FAILED) return 1e9;
  const std::uintptr_t at = (reinterpret_cast<std::uintptr_t>(map) + kHuge - 1) & ~(kHuge - 1);
  volatile char* p = reinterpret_cast<volatile char*>(at);
  madvise(const_cast<char*>(p), kHuge, huge ? MADV_HUGEPAGE : MADV_NOHUGEPAGE);
  timespec start{}, end{};
  clock_gettime(CLOCK_MONOTONIC, &start);
  for (std::size_t i = 0; i < kHuge; i += 4096) p[i] = 1;
  clock_gettime(CLOCK_MONOTONIC, &end);
  munmap(map, 2 * kHuge);
  return double(end.tv_sec - start.tv_sec) + 1e-9 * double(end.tv_nsec - start.tv_nsec);
}

/// Whether huge pages pay here: two fresh 2 MiB blocks of each kind written in alternation
/// (firstTouchSeconds), huge pages when theirs took less in total. On a kernel that reports its
/// free pages to the host the answer has gone both ways on machines of one kind: on 2026-12-21
/// a huge page's first touch was the slow one (400 MiB written in 4.6-6.0 s, against 0.17-0.33 s
/// on 4 KiB pages), on 2026-12-22 the 4 KiB pages were (0.84-0.86 s, against 0.04-0.59 s), so
/// the process measures instead of going by freePageReporting. Costs a few milliseconds, once.
inline bool hugePagesPay() {
  double huge = 0, small = 0;
  for (int round = 0; round < 2; ++round) {
    small += firstTouchSeconds(false);
    huge += firstTouchSeconds(true);
  }
  return huge < small;
}

/// The default of hugePages(): hugePagesPay(), measured once a process.
inline bool hugePagesByDefault() {
  static const bool byDefault = hugePagesPay();
  return byDefault;
}

/// What POINTFAN_ALLOCATOR asks for: "system" (plain malloc for every block), "huge-pages"
/// (blocks of 4 MiB or more on transparent huge pages), anything else or unset: the default,
/// huge pages where they pay (hugePagesByDefault).
inline bool hugePages() {
  const char* value = std::getenv("POINTFAN_ALLOCATOR");
  if (value != nullptr && std::strcmp(value, "system") == 0) return false;
  if (value != nullptr && std::strcmp(value, "huge-pages") == 0) return true;
  return hugePagesByDefault();
}

/// The name the benchmarks record: "huge-pages" or "system" (hugePages()).
inline const char* name() {
  return hugePages() ? "huge-pages" : "system";
}

}  // namespace pf::allocator
