// The programs' global operator new (apps/pointfan/huge_pages.cpp): blocks of 4 MiB or more
// aligned to 2 MiB and marked for transparent huge pages under POINTFAN_ALLOCATOR=huge-pages,
// and by default where huge pages measure faster to fault in (pf::allocator::hugePagesPay);
// POINTFAN_ALLOCATOR=system, and the default where they do not, make every block plain
// malloc. The mark is read back from /proc/self/smaps (the
// mapping's VmFlags carry "hg" after madvise(MADV_HUGEPAGE)), which does not depend on whether
// the kernel found a free huge page.

#include "apps/pointfan/huge_pages.h"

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

// A large block as the operator new gives it, written, and whether it came out marked.
void expectLargeBlock(bool huge) {
  const std::unique_ptr<char[]> block(new char[kBlock]);
  std::memset(block.get(), 1, kBlock);
  bool found = false;
  const bool marked = markedForHugePages(block.get(), found);
  EXPECT_TRUE(found) << "no mapping of the block in /proc/self/smaps";
  if (huge) {
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(block.get()) % kHugePage, 0u);
    EXPECT_TRUE(marked);
  } else {
    // glibc serves a block this large by its own mmap, with its 16-byte header in front.
    EXPECT_NE(reinterpret_cast<std::uintptr_t>(block.get()) % kHugePage, 0u);
    EXPECT_FALSE(marked);
  }
}

class HugePages : public ::testing::Test {
 protected:
  void TearDown() override { unsetenv("POINTFAN_ALLOCATOR"); }
};

TEST_F(HugePages, LargeBlocksAreMarkedOnRequest) {
  if (kSanitized) GTEST_SKIP() << "a sanitizer build keeps the sanitizer's allocator";
  if (!thpAvailable()) GTEST_SKIP() << "transparent huge pages are off on this kernel";
  setenv("POINTFAN_ALLOCATOR", "huge-pages", 1);
  expectLargeBlock(true);
}

TEST_F(HugePages, SystemAllocatorLeavesLargeBlocksUnmarked) {
  if (kSanitized) GTEST_SKIP() << "a sanitizer build keeps the sanitizer's allocator";
  setenv("POINTFAN_ALLOCATOR", "system", 1);
  expectLargeBlock(false);
}

TEST_F(HugePages, TheDefaultFollowsTheMeasurement) {
  if (kSanitized) GTEST_SKIP() << "a sanitizer build keeps the sanitizer's allocator";
  const bool pay = pf::allocator::hugePagesByDefault();
  EXPECT_EQ(pay, pf::allocator::hugePagesByDefault()) << "measured once a process";
  if (pay && !thpAvailable()) GTEST_SKIP() << "transparent huge pages are off on this kernel";
  unsetenv("POINTFAN_ALLOCATOR");
  expectLargeBlock(pay);
  setenv("POINTFAN_ALLOCATOR", "System", 1);  // the switches are exact: this is the default
  expectLargeBlock(pay);
}

TEST(FirstTouch, IsMeasuredOnFreshMemory) {
  // Both kinds of block can be mapped and written, and take a positive time that is far from
  // the failure value; without transparent huge pages the measurement must not prefer them.
  for (const bool huge : {false, true}) {
    const double s = pf::allocator::firstTouchSeconds(huge);
    EXPECT_GT(s, 0.0);
    EXPECT_LT(s, 1.0) << "2 MiB written in a second or more: the mapping failed";
  }
  if (!thpAvailable()) EXPECT_FALSE(pf::allocator::hugePagesPay());
}

}  // namespace
