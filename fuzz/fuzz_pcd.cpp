// libFuzzer target: the PCD reader (pointcloud/pcd_io.h through pointcloud/io.h readFile).
// PCD files: ascii, binary and binary_compressed (LZF).

#include "fuzz/fuzz_mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pf::fuzz::readMeshInput("input.pcd", data, size);
}
