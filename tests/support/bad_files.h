#pragma once
// Shared helpers of the readers' tests: files written byte for byte, the message of the
// InputError a call throws, and the table-driven check that every bad file is refused with a
// message naming the file and saying what is wrong.

#include "pointcloud/progress.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace pf::test {

/// Writes `bytes` to `path` exactly (binary mode, no newline translation).
inline void writeBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// The whole file at `path`, byte for byte.
inline std::string readBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Appends the bytes of `v` in this machine's (little-endian) order.
template <typename T>
void appendLittleEndian(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

/// The message of the InputError `f` throws ("" when it throws none; any other exception
/// passes through, so that a test sees it fail).
template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

/// A bad file: its name in the test's trace, its bytes and a part of the expected message.
struct BadFile {
  const char* name;
  std::string bytes;
  const char* expected;
};

/// Writes each case to `dir / "NAME.EXTENSION"` (`dir` a path or a TempDir), calls `read(path)`
/// and expects an InputError whose message starts with the path and ": " and contains the case's
/// expected text.
template <typename Dir, typename Read>
void expectRefused(const Dir& dir, const std::string& extension, const std::vector<BadFile>& cases,
                   Read&& read) {
  for (const BadFile& c : cases) {
    SCOPED_TRACE(c.name);
    const std::filesystem::path path = dir / (std::string(c.name) + extension);
    writeBytes(path, c.bytes);
    const std::string message = errorOf([&] { read(path); });
    EXPECT_EQ(message.rfind(path.string() + ": ", 0), 0u) << message;
    EXPECT_NE(message.find(c.expected), std::string::npos) << message;
  }
}

}  // namespace pf::test
