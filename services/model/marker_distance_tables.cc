#include "services/model/marker_distance_tables.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "services/model/kinematics.h"

namespace mocap::model {
namespace {

// Radical inverse in `base`: the Halton sequence, a deterministic low-discrepancy sampling.
double Halton(int index, int base) {
  double f = 1, r = 0;
  for (int i = index + 1; i > 0; i /= base) {
    f /= base;
    r += f * (i % base);
  }
  return r;
}

double Lerp(const std::vector<JointLimit>& limits, int k, double u, double lo, double hi) {
  if (!limits.empty()) {
    lo = limits[k].min_rad;
    hi = limits[k].max_rad;
  }
  return lo + u * (hi - lo);
}

// Distances and correlation scores of a bone table from the skeleton's offsets; t.bone, t.bin_m
// and t.sigma_m are set. Every pair's Gaussian is evaluated within 6 sigma of its distance only
// (beyond, it is below 2e-8): the table is cheap enough to refresh while tracking.
void FillBoneTable(const Skeleton& skeleton, BoneDistanceTable& t) {
  const int n = t.size();
  double longest = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double d =
          (skeleton.marker(t.markers[i]).offset - skeleton.marker(t.markers[j]).offset).norm();
      t.distance[i * n + j] = d;
      longest = std::max(longest, d);
    }
  if (n < 2) return;
  const double reach = 6 * t.sigma_m;
  const int bins = static_cast<int>((longest + reach) / t.bin_m) + 2;
  if (static_cast<int>(t.scores.size()) < bins) t.scores.resize(bins);
  std::fill(t.scores.begin(), t.scores.end(), 0.f);
  const double inv = 1.0 / (2 * t.sigma_m * t.sigma_m);
  const int last = static_cast<int>(t.scores.size()) - 1;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double dij = t.distance[i * n + j];
      const int lo = std::max(0, static_cast<int>((dij - reach) / t.bin_m));
      const int hi = std::min(last, static_cast<int>((dij + reach) / t.bin_m) + 1);
      for (int k = lo; k <= hi; ++k) {
        const double e = k * t.bin_m - dij;
        t.scores[k] = std::max(t.scores[k], static_cast<float>(std::exp(-e * e * inv)));
      }
    }
}

BoneDistanceTable BuildBoneTable(const Skeleton& skeleton, int b,
                                 const MarkerDistanceTableOptions& options) {
  BoneDistanceTable t;
  t.bone = b;
  t.markers = skeleton.bone(b).markers;
  t.bin_m = options.score_bin_m;
  t.sigma_m = std::max(options.sigma_m, options.fit_rms_sigmas * skeleton.bone(b).fit_rms_m);
  t.distance.assign(t.size() * t.size(), 0.0);
  FillBoneTable(skeleton, t);
  // Room for the bone's distances to grow by 10 cm when the tracker moves its markers
  // (UpdateBone) without allocating.
  t.scores.reserve(t.scores.size() + static_cast<size_t>(0.1 / t.bin_m));
  return t;
}

// Fills the [lo, hi] bins of one triple from the sampled distances; empty bins take the union of
// their nearest filled neighbours so that a distance between two samples is never refused.
void FillTriple(const std::vector<float>& d_xy, const std::vector<float>& d_xz, float start,
                int bins, double bin_m, float* lo, float* hi) {
  const float inf = std::numeric_limits<float>::infinity();
  std::fill(lo, lo + bins, inf);
  std::fill(hi, hi + bins, -inf);
  for (size_t s = 0; s < d_xy.size(); ++s) {
    int k = static_cast<int>((d_xy[s] - start) / bin_m);
    k = std::clamp(k, 0, bins - 1);
    lo[k] = std::min(lo[k], d_xz[s]);
    hi[k] = std::max(hi[k], d_xz[s]);
  }
  // Every bin also covers its neighbours: a distance near a bin edge is checked generously.
  std::vector<float> l(lo, lo + bins), h(hi, hi + bins);
  for (int k = 0; k < bins; ++k)
    for (int n = std::max(0, k - 1); n <= std::min(bins - 1, k + 1); ++n) {
      lo[k] = std::min(lo[k], l[n]);
      hi[k] = std::max(hi[k], h[n]);
    }
  for (int k = 0; k < bins; ++k) {
    if (lo[k] <= hi[k]) continue;
    int left = k - 1, right = k + 1;
    while (left >= 0 && lo[left] > hi[left]) --left;
    while (right < bins && lo[right] > hi[right]) ++right;
    float a = inf, b = -inf;
    if (left >= 0) a = std::min(a, lo[left]), b = std::max(b, hi[left]);
    if (right < bins) a = std::min(a, lo[right]), b = std::max(b, hi[right]);
    lo[k] = a;
    hi[k] = b;
  }
}

JointDistanceTable BuildJointTable(const Skeleton& skeleton, int b,
                                   const MarkerDistanceTableOptions& options) {
  JointDistanceTable t;
  const BoneDef& bone = skeleton.bone(b);
  t.bone = b;
  t.parent = bone.parent;
  t.parent_markers = skeleton.bone(bone.parent).markers;
  t.child_markers = bone.markers;
  t.bin_m = options.multi_marker_bin_m;
  const int np = t.parent_size(), nc = t.child_size(), nn = np + nc;
  if (np == 0 || nc == 0) return t;

  // Sampled positions of every marker in the parent frame; combined index as in the header.
  const int samples = bone.joint == v1::JOINT_TYPE_FIXED ? 1 : std::max(1, options.joint_samples);
  std::vector<double> params(skeleton.parameter_count(), 0.0);
  std::vector<float> dist(static_cast<size_t>(samples) * np * nc);
  for (int s = 0; s < samples; ++s) {
    SampleJointRange(bone, s, samples, params.data());
    const Eigen::Isometry3d parent_from_bone = ParentFromBone(bone, params.data());
    for (int j = 0; j < nc; ++j) {
      const Eigen::Vector3d c = parent_from_bone * skeleton.marker(t.child_markers[j]).offset;
      for (int i = 0; i < np; ++i)
        dist[(static_cast<size_t>(s) * np + i) * nc + j] =
            static_cast<float>((skeleton.marker(t.parent_markers[i]).offset - c).norm());
    }
  }
  t.d_min.assign(np * nc, std::numeric_limits<float>::infinity());
  t.d_max.assign(np * nc, 0.f);
  for (int s = 0; s < samples; ++s)
    for (int k = 0; k < np * nc; ++k) {
      const float d = dist[static_cast<size_t>(s) * np * nc + k];
      t.d_min[k] = std::min(t.d_min[k], d);
      t.d_max[k] = std::max(t.d_max[k], d);
    }

  // Multi-marker tables for every ordered triple spanning the joint.
  auto cross = [&](int s, int x, int y) {  // combined indices on different bones
    const int i = x < np ? x : y, j = x < np ? y - np : x - np;
    return dist[(static_cast<size_t>(s) * np + i) * nc + j];
  };
  std::vector<float> d_xy(samples), d_xz(samples);
  for (int x = 0; x < nn; ++x) {
    const bool x_parent = x < np;
    for (int y = 0; y < nn; ++y) {
      for (int z = 0; z < nn; ++z) {
        if (y == z || (y < np) == x_parent || (z < np) == x_parent) continue;
        for (int s = 0; s < samples; ++s) {
          d_xy[s] = cross(s, x, y);
          d_xz[s] = cross(s, x, z);
        }
        JointDistanceTable::Triple triple;
        const auto [mn, mx] = std::minmax_element(d_xy.begin(), d_xy.end());
        triple.start = *mn;
        triple.bins = std::max(1, static_cast<int>((*mx - *mn) / t.bin_m) + 1);
        triple.offset = static_cast<int>(t.lo.size());
        t.lo.resize(t.lo.size() + triple.bins);
        t.hi.resize(t.hi.size() + triple.bins);
        FillTriple(d_xy, d_xz, triple.start, triple.bins, t.bin_m, t.lo.data() + triple.offset,
                   t.hi.data() + triple.offset);
        t.triples.push_back(triple);
      }
    }
  }
  return t;
}

}  // namespace

void SampleJointRange(const BoneDef& bone, int k, int count, double* params) {
  double* p = params + bone.first_parameter;
  const double u0 = Halton(k, 2), u1 = Halton(k, 3), u2 = Halton(k, 5);
  switch (bone.joint) {
    case v1::JOINT_TYPE_HINGE:
      // Evenly spaced including both ends, so the extreme angles are in the table.
      p[0] = Lerp(bone.limits, 0, count > 1 ? double(k) / (count - 1) : 0.5, -M_PI, M_PI);
      break;
    case v1::JOINT_TYPE_UNIVERSAL:
      p[0] = Lerp(bone.limits, 0, u0, -M_PI, M_PI);
      p[1] = Lerp(bone.limits, 1, u1, -M_PI, M_PI);
      break;
    case v1::JOINT_TYPE_BALL:
      if (!bone.limits.empty()) {
        for (int c = 0; c < 3; ++c) p[c] = Lerp(bone.limits, c, c == 0 ? u0 : c == 1 ? u1 : u2, 0, 0);
      } else {
        // Uniform random rotation (Shoemake 1992) from three uniforms.
        const double a = std::sqrt(1 - u0), b = std::sqrt(u0);
        const Eigen::Quaterniond q(b * std::cos(2 * M_PI * u2), a * std::sin(2 * M_PI * u1),
                                   a * std::cos(2 * M_PI * u1), b * std::sin(2 * M_PI * u2));
        const Eigen::Vector3d v = RotationVectorFromQuaternion(q);
        p[0] = v.x();
        p[1] = v.y();
        p[2] = v.z();
      }
      break;
    default: break;
  }
}

void MarkerDistanceTables::UpdateBone(const Skeleton& skeleton, int b) {
  FillBoneTable(skeleton, bones_[b]);
}

int JointDistanceTable::TripleIndex(int x, int y, int z) const {
  // Triples were generated in (x, y, z) lexicographic order; count those before this one.
  const int np = parent_size(), nn = combined_size();
  if (x < 0 || y < 0 || z < 0 || x >= nn || y >= nn || z >= nn || y == z) return -1;
  const bool x_parent = x < np;
  if ((y < np) == x_parent || (z < np) == x_parent) return -1;
  int index = 0;
  for (int a = 0; a < nn; ++a) {
    const bool a_parent = a < np;
    const int other = a_parent ? nn - np : np;  // markers on the other bone
    if (a < x) {
      index += other * (other - 1);
      continue;
    }
    const int first = a_parent ? np : 0;
    return index + (y - first) * (other - 1) + (z - first) - (z > y ? 1 : 0);
  }
  return -1;
}

bool JointDistanceTable::TripleConsistent(int triple, float d_xy, float d_xz,
                                          float tolerance) const {
  const Triple& t = triples[triple];
  int k = static_cast<int>((d_xy - t.start) / static_cast<float>(bin_m));
  k = std::clamp(k, 0, t.bins - 1);
  return d_xz >= lo[t.offset + k] - tolerance && d_xz <= hi[t.offset + k] + tolerance;
}

Result<MarkerDistanceTables> MarkerDistanceTables::Build(
    const Skeleton& skeleton, const MarkerDistanceTableOptions& options) {
  if (!(options.sigma_m > 0) || !(options.score_bin_m > 0) || !(options.multi_marker_bin_m > 0))
    return InvalidArgument("marker distance tables: sigma_m, score_bin_m and multi_marker_bin_m "
                           "must be positive");
  if (!(options.fit_rms_sigmas >= 0))
    return InvalidArgument("marker distance tables: fit_rms_sigmas must not be negative");
  if (skeleton.bone_count() == 0) return InvalidArgument("marker distance tables: no bones");
  MarkerDistanceTables tables;
  tables.options_ = options;
  for (int b = 0; b < skeleton.bone_count(); ++b) {
    tables.bones_.push_back(BuildBoneTable(skeleton, b, options));
    tables.joints_.push_back(b == 0 ? JointDistanceTable{} : BuildJointTable(skeleton, b, options));
  }
  return tables;
}

}  // namespace mocap::model
