// Which allocator the programs' global operator new (huge_pages.cpp) uses for large blocks, and
// why; shared with the benchmarks, which name it in their JSON (bench/bench_report.h).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace pf::allocator {

/// Whether this kernel hands the memory it frees back to its hypervisor (virtio-balloon free
/// page reporting: feature bit 5 of a device bound to the virtio_balloon driver). There the
/// first touch of a transparent huge page costs some 25 ms (80 MB/s: 400 MiB first written in
/// 4.6-6.0 s, against 0.17-0.33 s on 4 KiB pages; three runs each of a C probe, mmap, madvise
/// and memset, on this kind of machine), since the free 2 MiB blocks it is made of are the ones
/// that were reported. Reads sysfs with the C library only (no operator new: this runs inside it).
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

/// What POINTFAN_ALLOCATOR asks for: "system" (plain malloc for every block), "huge-pages"
/// (blocks of 4 MiB or more on transparent huge pages), anything else or unset: the default,
/// huge pages unless the kernel reports free pages (freePageReporting, decided once a process).
inline bool hugePages() {
  const char* value = std::getenv("POINTFAN_ALLOCATOR");
  if (value != nullptr && std::strcmp(value, "system") == 0) return false;
  if (value != nullptr && std::strcmp(value, "huge-pages") == 0) return true;
  static const bool byDefault = !freePageReporting();
  return byDefault;
}

/// The name the benchmarks record: "huge-pages" or "system" (hugePages()).
inline const char* name() {
  return hugePages() ? "huge-pages" : "system";
}

}  // namespace pf::allocator
