#pragma once
// The body of the PLY, OFF, XYZ and PCD targets: the input is a file of that extension, read
// by readFile (dispatch by extension, then the format's reader) as `pointfan` reads it.

#include "fuzz/fuzz_input.h"
#include "pointcloud/io.h"
#include "pointcloud/progress.h"

#include <string>

namespace pf::fuzz {

/// Reads the input as `name` (its extension picks the reader); an accepted file must keep the
/// reader's promises (checkMesh). A refusal must be an InputError naming the file; a refusal
/// for non-finite coordinates is retried with dropInvalid, as `--drop-invalid` does.
inline int readMeshInput(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path path = writeInput(name, data, size);
  bool retryDropping = false;
  try {
    checkMesh(pointcloud::readFile(path).mesh);
  } catch (const pf::InputError& e) {
    const std::string what = e.what();
    if (what.rfind(path.string() + ":", 0) != 0) std::abort();  // must name the file first
    retryDropping = what.find("not finite") != std::string::npos;
  }
  if (retryDropping) {
    pointcloud::ReadOptions options;
    options.dropInvalid = true;
    try {
      const pointcloud::ReadResult r = pointcloud::readFile(path, options);
      checkMesh(r.mesh);
      if (r.dropped == 0) std::abort();  // it was refused for a non-finite vertex
    } catch (const pf::InputError& e) {
      if (std::string(e.what()).rfind(path.string() + ":", 0) != 0) std::abort();
    }
  }
  return 0;
}

}  // namespace pf::fuzz
