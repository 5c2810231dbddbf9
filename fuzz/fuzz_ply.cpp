// libFuzzer target: the PLY reader (pointcloud/ply_io.h through pointcloud/io.h readFile).
// PLY files: ascii, binary little and big endian (the header picks), faces, range grids.

#include "fuzz/fuzz_mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pf::fuzz::readMeshInput("input.ply", data, size);
}
