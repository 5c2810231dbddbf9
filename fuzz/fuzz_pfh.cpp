// libFuzzer target: the .pfh hierarchy reader (pointcloud/hierarchy.h readHierarchy), then
// reinsertion of what it accepted, as `pointfan refine H.pfh --level F` does.
//
// Every block of a .pfh file ends with a CRC-32, so random bytes almost never get past the
// header. Each input is therefore read twice: as it is, and with its checksums recomputed
// (walking the blocks as hierarchy.h describes them), which lets the fuzzer reach the
// semantic checks (counts, indices, rings) and reinsertion.

#include "fuzz/fuzz_input.h"
#include "pointcloud/hierarchy.h"
#include "pointcloud/progress.h"

#include <array>
#include <cstring>
#include <string>
#include <vector>

namespace {

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t crc = ~0u;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

// Little-endian fields of the byte string (the fuzz machines are little endian, as the format).
template <typename T>
T getAt(const std::vector<std::uint8_t>& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

/// Recomputes the CRC after the header, the coarse block and each record as far as the
/// declared sizes fit in `b`.
void fixChecksums(std::vector<std::uint8_t>& b) {
  constexpr std::size_t kFixedHeader = 4 + 4 + 8 + 8 + 8 + 4 + 4 + 4;
  if (b.size() < kFixedHeader + 4) return;
  const auto coarse = getAt<std::uint64_t>(b, 16);
  const auto flags = getAt<std::uint32_t>(b, 32);
  const auto fields = getAt<std::uint32_t>(b, 36);
  const auto scanners = getAt<std::uint32_t>(b, 40);
  std::size_t pos = kFixedHeader;
  auto fits = [&](std::uint64_t n) { return n <= b.size() && pos <= b.size() - n; };
  for (std::uint64_t f = 0; f < 2ull * fields; ++f) {
    if (!fits(4)) return;
    const auto len = getAt<std::uint32_t>(b, pos);
    pos += 4;
    if (!fits(len)) return;
    pos += len;
  }
  if (!fits(std::uint64_t(scanners) * 24 + 4)) return;
  pos += std::size_t(scanners) * 24;
  auto putCrc = [&](std::size_t begin) {
    const std::uint32_t crc = crc32(b.data() + begin, pos - begin);
    std::memcpy(b.data() + pos, &crc, 4);
    pos += 4;
  };
  putCrc(0);
  const std::uint64_t attributes =
      ((flags & 1) ? 12 : 0) + ((flags & 2) ? 12 : 0) + ((flags & 4) ? 4 : 0) + 8ull * fields;
  const std::uint64_t pointBytes = 28 + attributes;
  if (coarse > b.size() / pointBytes || !fits(coarse * pointBytes + 4)) return;
  std::size_t begin = pos;
  pos += std::size_t(coarse * pointBytes);
  putCrc(begin);
  while (fits(6)) {
    begin = pos;
    const std::uint8_t m = b[pos + 5];
    const std::uint64_t bytes = 6 + std::uint64_t(m) * 8 + 24 + attributes;
    if (!fits(bytes + 4)) return;
    pos += std::size_t(bytes);
    putCrc(begin);
  }
}

// Memory of reading and reinsertion grows with the declared total (one flag and one position per
// point); a file may end inside its records and still be valid (progressive transmission), so a
// small file can rightly announce a huge cloud. Such inputs would only measure the allocator.
constexpr std::uint64_t kMaxDeclaredPoints = 1u << 22;

void readAndReinsert(const std::vector<std::uint8_t>& bytes) {
  if (bytes.size() >= 16 && getAt<std::uint64_t>(bytes, 8) > kMaxDeclaredPoints) return;
  const std::filesystem::path path = pf::fuzz::writeInput("input.pfh", bytes.data(), bytes.size());
  try {
    const pf::pointcloud::HierarchyReadResult r = pf::pointcloud::readHierarchy(path);
    const pf::pointcloud::MultiresolutionHierarchy& h = r.hierarchy;
    if (h.ringOffsets.size() != h.records() + 1 || h.details.size() != h.records() ||
        h.coarseIds.size() != h.coarse.size() ||
        r.recordsMissing + h.records() != r.recordsInHeader)
      std::abort();
    for (double level : {0.0, 0.5, 1.0}) {
      const std::size_t target = pf::pointcloud::levelPoints(h, level);
      const pf::pointcloud::LevelCloud out = pf::pointcloud::reinsert(h, target);
      if (out.cloud.size() != target || out.ids.size() != target) std::abort();
      pf::fuzz::checkMesh({out.cloud, {}}, /*finite=*/false);
    }
  } catch (const pf::InputError& e) {
    if (std::string(e.what()).rfind(path.string() + ":", 0) != 0 &&
        std::string(e.what()).rfind("reinsert:", 0) != 0)
      std::abort();  // refusals name the file (reinsert's own errors name the step)
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> bytes(data, data + size);
  readAndReinsert(bytes);
  fixChecksums(bytes);
  if (!std::equal(bytes.begin(), bytes.end(), data)) readAndReinsert(bytes);
  return 0;
}
