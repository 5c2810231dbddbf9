// libFuzzer target: the XYZ reader (pointcloud/xyz_io.h through pointcloud/io.h readFile).
// XYZ point lists (3 or 6 columns, commas, comments).

#include "fuzz/fuzz_mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pf::fuzz::readMeshInput("input.xyz", data, size);
}
