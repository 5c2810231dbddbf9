// libFuzzer target: the OFF reader (pointcloud/off_io.h through pointcloud/io.h readFile).
// OFF files ([ST][C][N]OFF, comments, polygons).

#include "fuzz/fuzz_mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pf::fuzz::readMeshInput("input.off", data, size);
}
