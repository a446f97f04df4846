#include "services/sim/ir_image.h"

#include <algorithm>
#include <cmath>

#include "services/sim/random.h"

namespace mocap::sim {

v1::CameraImage RenderIrImage(const v1::BlobFrame& blobs, const IrImageOptions& o, uint64_t seed) {
  v1::CameraImage image;
  *image.mutable_header() = blobs.header();
  image.set_camera_id(blobs.camera_id());
  image.set_width(blobs.width());
  image.set_height(blobs.height());
  image.set_exposure_us(o.exposure_us);
  const int w = static_cast<int>(blobs.width()), h = static_cast<int>(blobs.height());
  std::vector<float> light(static_cast<size_t>(w) * h, 0.0f);
  const double sigma = std::max(o.blur_px, 0.05);
  for (const v1::Blob& b : blobs.blobs()) {
    const double radius = std::sqrt(std::max(b.area_px(), 0.0) / M_PI);
    if (radius <= 0) continue;
    // Relative brightness: the blob's intensity per area against a fully lit spot's.
    const double full = 220 * b.area_px();
    const double gain = full > 0 ? std::clamp(b.intensity() / full, 0.05, 1.5) : 1.0;
    const double reach = radius + 4 * sigma + 1;
    const int x0 = std::max(0, static_cast<int>(std::floor(b.x() - reach)));
    const int x1 = std::min(w - 1, static_cast<int>(std::ceil(b.x() + reach)));
    const int y0 = std::max(0, static_cast<int>(std::floor(b.y() - reach)));
    const int y1 = std::min(h - 1, static_cast<int>(std::ceil(b.y() + reach)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        // A uniformly lit disc blurred by a Gaussian: across the edge the profile is
        // 0.5 erfc((r - R) / (sqrt 2 sigma)).
        const double r = std::hypot(x - b.x(), y - b.y());
        const double v = 0.5 * std::erfc((r - radius) / (std::sqrt(2.0) * sigma));
        light[static_cast<size_t>(y) * w + x] += static_cast<float>(o.peak * gain * v);
      }
  }
  Rng rng(MixSeed(seed, kSeedImage));
  std::string* pixels = image.mutable_pixels();
  pixels->resize(light.size());
  for (size_t i = 0; i < light.size(); ++i) {
    const double v = o.background + light[i] + o.read_noise * rng.Normal();
    (*pixels)[i] = static_cast<char>(static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L)));
  }
  return image;
}

}  // namespace mocap::sim
