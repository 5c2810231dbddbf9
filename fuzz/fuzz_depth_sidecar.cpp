// libFuzzer target: the JSON sidecar of a depth image (registration/depth_image_io.h
// readDepthImage), as the TSDF baseline reads a `pointfan scan` folder. The input is the
// sidecar; the image beside it is a fixed 4 x 3 16-bit PNG, so sidecars that match it go on to
// the decoding of the pixels. Both ways in are tried: the image path (sidecar found beside it)
// and the sidecar path (the image named by its `depth_png`).

#include "fuzz/fuzz_input.h"
#include "pointcloud/progress.h"
#include "registration/depth_image_io.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <string>
#include <vector>

namespace {

constexpr int kWidth = 4, kHeight = 3;

/// Writes the fixed image once: a ramp of 16-bit depths with one pixel of no depth (0).
const std::filesystem::path& fixedImage() {
  static const std::filesystem::path path = [] {
    cv::Mat mat(kHeight, kWidth, CV_16UC1);
    for (int v = 0; v < kHeight; ++v)
      for (int u = 0; u < kWidth; ++u)
        mat.at<std::uint16_t>(v, u) = std::uint16_t(1000 + 100 * v + u);
    mat.at<std::uint16_t>(0, 0) = 0;
    std::vector<unsigned char> png;
    if (!cv::imencode(".png", mat, png)) std::abort();
    return pf::fuzz::writeInput("input.png", png.data(), png.size());
  }();
  return path;
}

void readAndCheck(const std::filesystem::path& path, const std::filesystem::path& sidecar) {
  try {
    const pf::registration::DepthImageFile d = pf::registration::readDepthImage(path);
    const auto& in = d.image.intrinsics;
    if (in.width != kWidth || in.height != kHeight) std::abort();  // must match the image
    if (d.image.depth.size() != std::size_t(kWidth) * kHeight) std::abort();
    for (float z : d.image.depth)
      if (!std::isfinite(z) || z < 0) std::abort();
    if (!d.pose.allFinite() || !(d.depthScale > 0)) std::abort();
  } catch (const pf::InputError& e) {
    const std::string what = e.what();
    // Refusals name the sidecar or the image (the one named by depth_png may be any file).
    if (what.rfind(sidecar.string() + ":", 0) != 0 && what.rfind(path.string() + ":", 0) != 0 &&
        what.find(": ") == std::string::npos)
      std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path& image = fixedImage();
  const std::filesystem::path sidecar = pf::fuzz::writeInput("input.json", data, size);
  readAndCheck(image, sidecar);
  readAndCheck(sidecar, sidecar);
  return 0;
}
