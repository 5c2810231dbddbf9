// The programs' global operator new (apps/pointfan/huge_pages.cpp): blocks of 4 MiB or more
// aligned to 2 MiB and marked for transparent huge pages, unless POINTFAN_ALLOCATOR=system,
// which makes every block plain malloc. The mark is read back from /proc/self/smaps (the
// mapping's VmFlags carry "hg" after madvise(MADV_HUGEPAGE)), which does not depend on whether
// the kernel found a free huge page.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

namespace {

constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kBlock = std::size_t(16) << 20;  // well above the 4 MiB threshold

// Whether the mapping holding `p` is marked MADV_HUGEPAGE; false when smaps is unreadable.
bool markedForHugePages(const void* p, bool& found) {
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  found = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= at && at < hi;
      found = found || inside;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line.find(" hg") != std::string::npos;
  }
  return false;
}

// huge_pages.cpp leaves the sanitizers' allocators in place (it compiles to nothing there).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

bool thpAvailable() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  std::getline(in, modes);
  return !modes.empty() && modes.find("[never]") == std::string::npos;
}

class HugePages : public ::testing::Test {
 protected:
  void TearDown() override { unsetenv("POINTFAN_ALLOCATOR"); }
};

TEST_F(HugePages, LargeBlocksAreAlignedAndMarkedByDefault) {
  if (kSanitized) GTEST_SKIP() << "a sanitizer build keeps the sanitizer's allocator";
  if (!thpAvailable()) GTEST_SKIP() << "transparent huge pages are off on this kernel";
  unsetenv("POINTFAN_ALLOCATOR");
  const std::unique_ptr<char[]> block(new char[kBlock]);
  std::memset(block.get(), 1, kBlock);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(block.get()) % kHugePage, 0u);
  bool found = false;
  EXPECT_TRUE(markedForHugePages(block.get(), found));
  EXPECT_TRUE(found) << "no mapping of the block in /proc/self/smaps";
}

TEST_F(HugePages, SystemAllocatorLeavesLargeBlocksUnmarked) {
  if (kSanitized) GTEST_SKIP() << "a sanitizer build keeps the sanitizer's allocator";
  setenv("POINTFAN_ALLOCATOR", "system", 1);
  const std::unique_ptr<char[]> block(new char[kBlock]);
  std::memset(block.get(), 1, kBlock);
  // glibc serves a block this large by its own mmap, with its 16-byte header in front.
  EXPECT_NE(reinterpret_cast<std::uintptr_t>(block.get()) % kHugePage, 0u);
  bool found = false;
  EXPECT_FALSE(markedForHugePages(block.get(), found));
  EXPECT_TRUE(found) << "no mapping of the block in /proc/self/smaps";
}

TEST_F(HugePages, OtherValuesKeepTheDefault) {
  if (kSanitized) GTEST_SKIP() << "a sanitizer build keeps the sanitizer's allocator";
  if (!thpAvailable()) GTEST_SKIP() << "transparent huge pages are off on this kernel";
  setenv("POINTFAN_ALLOCATOR", "System", 1);  // the switch is exactly "system"
  const std::unique_ptr<char[]> block(new char[kBlock]);
  std::memset(block.get(), 1, kBlock);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(block.get()) % kHugePage, 0u);
  bool found = false;
  EXPECT_TRUE(markedForHugePages(block.get(), found));
}

}  // namespace
