#pragma once
// The PCD format of the Point Cloud Library (v0.7): reading ascii, binary and
// binary_compressed (LZF) files.

#include "pointcloud/io.h"

#include <cstddef>
#include <filesystem>
#include <string>

namespace pf::pointcloud {

/// Reads a PCD file: fields `x y z` as positions, `normal_x normal_y normal_z` as normals,
/// `rgb` / `rgba` (packed 0x00RRGGBB in a float or a uint32; alpha ignored) as colours, every
/// other field as a ScalarField (PLY type from SIZE/TYPE: F4 float, F8 double, I1/U1 char/uchar,
/// I2/U2 short/ushort, I4/U4 int/uint, 8-byte integers as double; a field of COUNT k > 1 gives
/// k scalars `name_0` .. `name_{k-1}`; `_` padding fields are skipped). SIZE, TYPE and COUNT
/// are honoured in all three encodings. Throws InputError starting with the path for anything
/// the file does not hold as declared (including non-finite points unless dropInvalid).
ReadResult readPcd(const std::filesystem::path& path, const ReadOptions& options = {});

/// Decompresses an LZF stream (PCD's binary_compressed) of exactly `outSize` bytes with liblzf.
/// Returns false when the stream is corrupt, does not give exactly `outSize` bytes, or a size
/// exceeds liblzf's 32-bit lengths (never reads or writes out of bounds).
bool lzfDecompress(const unsigned char* in, std::size_t inSize, unsigned char* out,
                   std::size_t outSize);

}  // namespace pf::pointcloud
