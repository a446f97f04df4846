// 8-bit grey infrared images of the studio's cameras, for testing a blob detector: each blob of
// a BlobFrame becomes a bright spot with the profile of a lit retro-reflective ball seen through
// a lens (a flat-topped disc of the blob's radius, edges blurred by a Gaussian point-spread
// function, saturating at 255), on a dark background with Gaussian read noise.
//
//   v1::CameraImage image = RenderIrImage(blob_frame, {}, /*seed=*/frame);
#pragma once

#include <cstdint>

#include "mocap/v1/camera.pb.h"

namespace mocap::sim {

struct IrImageOptions {
  // Mean grey level of the background (dark current and ambient IR).
  double background = 6;
  // Standard deviation of the sensor noise, grey levels.
  double read_noise = 1.5;
  // Grey level at the centre of a fully lit spot before clipping at 255.
  double peak = 300;
  // Sigma of the lens's point-spread function, pixels.
  double blur_px = 0.7;
  double exposure_us = 500;
};

// The image of `blobs` (width, height and header copied from it). A blob's radius is
// sqrt(area_px / π); its intensity scales the peak. Deterministic per seed.
v1::CameraImage RenderIrImage(const v1::BlobFrame& blobs, const IrImageOptions& options,
                              uint64_t seed);

}  // namespace mocap::sim
