#include "services/sim/blobs.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "services/model/kinematics.h"
#include "services/sim/occlusion.h"
#include "services/sim/random.h"

namespace mocap::sim {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// A marker image before merging.
struct Spot {
  Vector2d centre;
  double radius;
  double intensity;
  BlobTruth truth;
};

// Grey-level sum of a fully lit spot per pixel of area (the IR image's peak is ~255).
constexpr double kIntensityPerPixel = 220;

}  // namespace

struct BlobRenderer::Image {
  std::vector<Spot> spots;
  std::vector<int> group;
};

Status BlobOptions::Validate() const {
  if (!(centroid_noise_px >= 0 && centroid_noise_px <= 5))
    return InvalidArgument("blob centroid_noise_px " + std::to_string(centroid_noise_px) + " out of range (0..5 px)");
  if (!(ghost_rate >= 0 && ghost_rate <= 1))
    return InvalidArgument("blob ghost_rate " + std::to_string(ghost_rate) + " out of range (0..1)");
  if (!(drop_rate >= 0 && drop_rate <= 1))
    return InvalidArgument("blob drop_rate " + std::to_string(drop_rate) + " out of range (0..1)");
  if (!(merge_factor >= 0 && merge_factor <= 3))
    return InvalidArgument("blob merge_factor " + std::to_string(merge_factor) + " out of range (0..3)");
  if (!(min_radius_px >= 0.5 && min_radius_px <= 20))
    return InvalidArgument("blob min_radius_px " + std::to_string(min_radius_px) + " out of range (0.5..20 px)");
  return Status::Ok();
}

BlobOptions BlobOptions::FromScenario(const ScenarioOptions& options) {
  BlobOptions b;
  b.centroid_noise_px = options.blob_noise_px;
  b.ghost_rate = options.ghost_rate;
  return b;
}

BlobRenderer::BlobRenderer(const Scenario& scenario, const BlobOptions& options)
    : scenario_(scenario), options_(options) {
  status_ = options.Validate();
  for (const v1::Camera& c : scenario.rig.cameras()) {
    Result<CameraModel> m = CameraModel::FromProto(c);
    if (!m.ok()) {
      status_ = m.status();
      return;
    }
    cameras_.push_back(std::move(m).value());
  }
}

void BlobRenderer::Render(int frame, std::vector<v1::BlobFrame>* out,
                          std::vector<std::vector<BlobTruth>>* truth) {
  out->resize(cameras_.size());
  if (truth) truth->resize(cameras_.size());
  if (!status_.ok() || frame < 0 || frame >= scenario_.frame_count) {
    out->clear();
    if (truth) truth->clear();
    return;
  }
  // Flesh of every actor in this frame.
  WorldCapsules flesh;
  std::vector<Eigen::Isometry3d> poses;
  for (size_t k = 0; k < scenario_.actors.size(); ++k) {
    const ActorTruth& a = scenario_.actors[k];
    model::ForwardKinematics(a.skeleton(), a.Parameters(frame), &poses);
    flesh.Add(a.body, poses, static_cast<int>(k));
  }
  const double marker_radius = 0.007;
  Image image;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    const CameraModel& cam = cameras_[c];
    Rng rng(MixSeed(scenario_.seed, kSeedBlobs, static_cast<uint64_t>(frame) * 4096 + c));
    flesh.SetEye(cam.Centre());
    image.spots.clear();
    for (size_t k = 0; k < scenario_.actors.size(); ++k) {
      const ActorTruth& a = scenario_.actors[k];
      for (int m = 0; m < a.marker_count(); ++m) {
        const Vector3d& x = a.Marker(frame, m);
        Vector2d pixel;
        if (!cam.ProjectVisible(x, &pixel)) continue;
        ++summary_.in_view;
        // Hidden by the scenario's random occlusion: the 3D cloud lacks it although two
        // cameras could see it, so some occluder hides it from all of them.
        const bool random_hidden = !a.Observed(frame, m) && a.CameraCount(frame, m) >= 2;
        if (random_hidden || flesh.BlocksFromEye(x, 0.009)) {
          ++summary_.occluded;
          continue;
        }
        if (rng.Bernoulli(options_.drop_rate)) {
          ++summary_.dropped;
          continue;
        }
        const double depth = cam.ToCamera(x).z();
        Spot s;
        s.radius = std::max(options_.min_radius_px, cam.fx() * marker_radius / depth);
        s.centre = pixel + options_.centroid_noise_px * Vector2d(rng.Normal(), rng.Normal());
        s.intensity = kIntensityPerPixel * M_PI * s.radius * s.radius * rng.Uniform(0.85, 1.0);
        s.truth = {static_cast<int>(k), m, 1};
        image.spots.push_back(s);
      }
    }
    // Merge overlapping spots (union-find over all pairs; a frame has a few hundred at most).
    const int n = static_cast<int>(image.spots.size());
    image.group.resize(n);
    std::iota(image.group.begin(), image.group.end(), 0);
    auto root = [&](int i) {
      while (image.group[i] != i) i = image.group[i] = image.group[image.group[i]];
      return i;
    };
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const Spot& a = image.spots[i];
        const Spot& b = image.spots[j];
        if ((a.centre - b.centre).norm() < options_.merge_factor * (a.radius + b.radius))
          image.group[root(j)] = root(i);
      }
    v1::BlobFrame& bf = (*out)[c];
    bf.Clear();
    std::vector<BlobTruth> blob_truth;
    struct Made {
      v1::Blob blob;
      BlobTruth truth;
    };
    std::vector<Made> made;
    for (int i = 0; i < n; ++i) {
      if (root(i) != i) continue;
      double weight = 0, area = 0, brightest = -1;
      Vector2d centre = Vector2d::Zero();
      BlobTruth t;
      int members = 0;
      Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
      double max_radius = 0;
      for (int j = 0; j < n; ++j) {
        if (root(j) != i) continue;
        const Spot& s = image.spots[j];
        centre += s.intensity * s.centre;
        weight += s.intensity;
        area += M_PI * s.radius * s.radius;
        lo = lo.cwiseMin(s.centre);
        hi = hi.cwiseMax(s.centre);
        max_radius = std::max(max_radius, s.radius);
        if (s.intensity > brightest) {
          brightest = s.intensity;
          t = s.truth;
        }
        ++members;
      }
      t.merged = members;
      summary_.merged_away += members - 1;
      Made m;
      m.blob.set_x(centre.x() / weight);
      m.blob.set_y(centre.y() / weight);
      m.blob.set_area_px(area);
      m.blob.set_intensity(weight);
      const Vector2d span = hi - lo;
      m.blob.set_major_axis_px(2 * max_radius + span.norm());
      m.blob.set_minor_axis_px(2 * max_radius);
      m.blob.set_angle_rad(span.norm() > 0 ? std::atan2(span.y(), span.x()) : 0.0);
      m.truth = t;
      made.push_back(m);
    }
    // Ghosts: reflections near real blobs, and stray lights anywhere.
    const int real = static_cast<int>(made.size());
    const int ghosts = rng.Poisson(options_.ghost_rate * real);
    for (int g = 0; g < ghosts; ++g) {
      Vector2d p;
      if (real > 0 && rng.Bernoulli(0.6)) {
        const v1::Blob& near = made[rng.Int(0, real - 1)].blob;
        const double angle = rng.Uniform(0, 2 * M_PI), distance = rng.Uniform(8, 40);
        p = Vector2d(near.x(), near.y()) + distance * Vector2d(std::cos(angle), std::sin(angle));
      } else {
        p = Vector2d(rng.Uniform(0, cam.width() - 1), rng.Uniform(0, cam.height() - 1));
      }
      if (!cam.InImage(p, 1)) p = Vector2d(rng.Uniform(0, cam.width() - 1), rng.Uniform(0, cam.height() - 1));
      const double r = rng.Uniform(options_.min_radius_px, 3.5);
      Made m;
      m.blob.set_x(p.x());
      m.blob.set_y(p.y());
      m.blob.set_area_px(M_PI * r * r);
      m.blob.set_intensity(kIntensityPerPixel * M_PI * r * r * rng.Uniform(0.3, 0.9));
      m.blob.set_major_axis_px(2 * r);
      m.blob.set_minor_axis_px(2 * r);
      m.truth = {-1, -1, 0};
      made.push_back(m);
      ++summary_.ghosts;
    }
    // A detector reports blobs in raster order.
    std::sort(made.begin(), made.end(), [](const Made& a, const Made& b) {
      return a.blob.y() != b.blob.y() ? a.blob.y() < b.blob.y() : a.blob.x() < b.blob.x();
    });
    bf.mutable_header()->set_sequence(static_cast<uint64_t>(frame));
    bf.mutable_header()->set_frame_number(frame);
    bf.mutable_header()->set_capture_time_ns(scenario_.CaptureTimeNs(frame));
    bf.mutable_header()->set_source_id(cam.id());
    bf.set_camera_id(cam.id());
    bf.set_width(static_cast<uint32_t>(cam.width()));
    bf.set_height(static_cast<uint32_t>(cam.height()));
    for (const Made& m : made) {
      *bf.add_blobs() = m.blob;
      blob_truth.push_back(m.truth);
    }
    summary_.blobs += static_cast<int64_t>(made.size());
    if (truth) (*truth)[c] = std::move(blob_truth);
  }
}

}  // namespace mocap::sim
