#include "pointcloud/atomic_file.h"

#include "pointcloud/progress.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <system_error>

namespace pf::pointcloud {

namespace fs = std::filesystem;

namespace {
constexpr std::size_t kBufferBytes = 1 << 20;  // large writes: PLY bodies are hundreds of MB
std::atomic<unsigned> gTemporaryCounter{0};     // only makes names unique within the process
}  // namespace

std::string temporaryPrefix(const fs::path& destination) {
  return "." + destination.filename().string() + "." + std::to_string(::getpid()) + ".";
}

AtomicFile::AtomicFile(const fs::path& destination) : destination_(destination) {
  const std::string name = destination.string();
  if (destination.filename().empty()) throw InputError(name + ": not a file name");
  std::error_code ec;
  if (fs::is_directory(destination, ec)) throw InputError(name + ": is a directory");
  // The rename at the end would replace whatever the name holds: a device (/dev/null), a FIFO
  // or a socket must never be swapped for a regular file.
  if (fs::exists(fs::symlink_status(destination, ec)) && !fs::is_regular_file(destination, ec))
    throw InputError(name + ": exists and is not a regular file (a device, FIFO or socket); "
                            "choose a file name");
  fs::path dir = destination.parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) throw InputError(name + ": folder " + dir.string() + " does not exist");
  temporary_ = dir / (temporaryPrefix(destination) + std::to_string(gTemporaryCounter++) + ".pftmp");
  file_ = std::fopen(temporary_.c_str(), "wb");
  if (!file_) throw InputError(name + ": cannot write (" + std::strerror(errno) + ")");
  buffer_ = new char[kBufferBytes];
  std::setvbuf(file_, buffer_, _IOFBF, kBufferBytes);
}

AtomicFile::~AtomicFile() {
  if (file_) {
    std::fclose(file_);
    std::error_code ec;
    fs::remove(temporary_, ec);
  }
  delete[] buffer_;
}

void AtomicFile::write(const void* data, std::size_t size) {
  if (size == 0) return;
  if (std::fwrite(data, 1, size, file_) != size)
    throw std::runtime_error(destination_.string() + ": write failed (" + std::strerror(errno) + ")");
}

void AtomicFile::commit() {
  const int flushed = std::fflush(file_);
  const int error = flushed != 0 ? errno : 0;
  const int closed = std::fclose(file_);
  file_ = nullptr;
  std::error_code ec;
  if (flushed != 0 || closed != 0) {
    fs::remove(temporary_, ec);
    throw std::runtime_error(destination_.string() + ": write failed (" +
                             std::strerror(error ? error : errno) + ")");
  }
  fs::rename(temporary_, destination_, ec);
  if (ec) {
    fs::remove(temporary_, ec);
    throw std::runtime_error(destination_.string() + ": cannot rename into place");
  }
}

void writeTextFileAtomically(const fs::path& destination, const std::string& text) {
  AtomicFile file(destination);
  file.write(text);
  file.commit();
}

}  // namespace pf::pointcloud
