#pragma once
// Writing a file so that it appears whole or not at all.

#include <cstdio>
#include <filesystem>
#include <string>

namespace pf::pointcloud {

/// A file written under a temporary name beside its destination and renamed onto it by
/// commit(). If commit() is never reached (an exception, a full disk) the destructor removes
/// the temporary file, so the destination is either the complete new file or untouched.
/// The temporary name is `<dir>/.<name>.<pid>.<n>.pftmp` (see temporaryPattern).
class AtomicFile {
 public:
  /// Opens the temporary file; throws InputError naming `destination` when its folder does not
  /// exist or cannot be written, or when `destination` is a folder.
  explicit AtomicFile(const std::filesystem::path& destination);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// The open stream (binary mode), buffered with a large buffer.
  std::FILE* stream() { return file_; }

  /// Writes `size` bytes; throws std::runtime_error naming the destination on a short write
  /// (disk full).
  void write(const void* data, std::size_t size);
  void write(const std::string& text) { write(text.data(), text.size()); }

  /// Flushes, closes and renames onto the destination; throws naming the destination on
  /// failure (then nothing is left behind).
  void commit();

  const std::filesystem::path& destination() const { return destination_; }

 private:
  std::filesystem::path destination_;
  std::filesystem::path temporary_;
  std::FILE* file_ = nullptr;
  char* buffer_ = nullptr;
};

/// The prefix every temporary file for `destination` written by this process starts with:
/// `.<name>.<pid>.` in the destination's folder (used to clean up after an interrupt).
std::string temporaryPrefix(const std::filesystem::path& destination);

/// Writes `text` to `destination` atomically (AtomicFile).
void writeTextFileAtomically(const std::filesystem::path& destination, const std::string& text);

}  // namespace pf::pointcloud
