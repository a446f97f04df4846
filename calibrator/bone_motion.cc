#include "calibrator/bone_motion.h"

#include <Eigen/SVD>
#include <algorithm>

namespace mocap::calibrator {

Eigen::Isometry3d FitRigidTransform(std::span<const Eigen::Vector3d> from,
                                    std::span<const Eigen::Vector3d> to) {
  const size_t n = from.size();
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    ca += from[i];
    cb += to[i];
  }
  ca /= static_cast<double>(n);
  cb /= static_cast<double>(n);
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) h += (from[i] - ca) * (to[i] - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = svd.matrixV() * d * svd.matrixU().transpose();
  t.translation() = cb - t.linear() * ca;
  return t;
}

namespace {

// Largest distance of a point from the line through the two points farthest apart.
double Spread(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return 0;
  size_t a = 0, b = 1;
  double far = -1;
  for (size_t i = 0; i < points.size(); ++i)
    for (size_t j = i + 1; j < points.size(); ++j)
      if ((points[i] - points[j]).norm() > far) {
        far = (points[i] - points[j]).norm();
        a = i;
        b = j;
      }
  const Eigen::Vector3d u = (points[b] - points[a]).normalized();
  double spread = 0;
  for (const auto& p : points) {
    const Eigen::Vector3d v = p - points[a];
    spread = std::max(spread, (v - v.dot(u) * u).norm());
  }
  return spread;
}

}  // namespace

BoneMotion EstimateBoneMotion(const LabelledSequence& sequence, const std::vector<int>& markers) {
  BoneMotion motion;
  motion.markers = markers;
  const int n = static_cast<int>(markers.size());
  const int frames = sequence.frame_count;
  motion.world_from_local.assign(frames, Eigen::Isometry3d::Identity());
  motion.valid.assign(frames, 0);
  if (n < 3) return motion;
  // Start from the frame that shows the most of these markers.
  int start = 0, most = -1;
  for (int f = 0; f < frames; ++f) {
    int seen = 0;
    for (int m : markers) seen += sequence.present(m, f);
    if (seen > most) {
      most = seen;
      start = f;
    }
    if (seen == n) break;
  }
  if (most < 3) return motion;
  motion.shape.assign(n, MissingPoint());
  for (int i = 0; i < n; ++i)
    if (sequence.present(markers[i], start)) motion.shape[i] = sequence.positions[markers[i]][start];
  std::vector<Eigen::Vector3d> from, to;
  // Two passes of Procrustes averaging: fit the current shape to each frame, carry the observed
  // markers back into the local frame and average them there.
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<Eigen::Vector3d> sum(n, Eigen::Vector3d::Zero());
    std::vector<int> count(n, 0);
    double sq = 0;
    long long samples = 0;
    for (int f = 0; f < frames; ++f) {
      from.clear();
      to.clear();
      for (int i = 0; i < n; ++i)
        if (IsPresent(motion.shape[i]) && sequence.present(markers[i], f)) {
          from.push_back(motion.shape[i]);
          to.push_back(sequence.positions[markers[i]][f]);
        }
      if (from.size() < 3 || Spread(from) < 0.008) {
        motion.valid[f] = 0;
        continue;
      }
      const Eigen::Isometry3d t = FitRigidTransform(from, to);
      motion.world_from_local[f] = t;
      motion.valid[f] = 1;
      const Eigen::Isometry3d inv = t.inverse();
      for (int i = 0; i < n; ++i) {
        if (!sequence.present(markers[i], f)) continue;
        const Eigen::Vector3d local = inv * sequence.positions[markers[i]][f];
        sum[i] += local;
        ++count[i];
        if (IsPresent(motion.shape[i])) {
          sq += (local - motion.shape[i]).squaredNorm();
          ++samples;
        }
      }
    }
    motion.fit_rms_m = samples > 0 ? std::sqrt(sq / samples) : 0;
    for (int i = 0; i < n; ++i)
      if (count[i] > 0) motion.shape[i] = sum[i] / count[i];
  }
  // Re-centre the local frame on the centroid so that its origin means something.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int known = 0;
  for (const auto& p : motion.shape)
    if (IsPresent(p)) {
      centroid += p;
      ++known;
    }
  centroid /= std::max(1, known);
  for (auto& p : motion.shape)
    if (IsPresent(p)) p -= centroid;
  for (int f = 0; f < frames; ++f)
    if (motion.valid[f]) motion.world_from_local[f] = motion.world_from_local[f] *
                                                      Eigen::Translation3d(centroid);
  std::vector<Eigen::Vector3d> known_shape;
  for (const auto& p : motion.shape)
    if (IsPresent(p)) known_shape.push_back(p);
  motion.rigid = known == n && Spread(known_shape) > 0.01;
  if (!motion.rigid) std::fill(motion.valid.begin(), motion.valid.end(), 0);
  return motion;
}

}  // namespace mocap::calibrator
