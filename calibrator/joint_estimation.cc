#include "calibrator/joint_estimation.h"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "calibrator/frame_noise_joint.h"
#include "calibrator/point_prior.h"
#include "services/model/kinematics.h"

namespace mocap::calibrator {
namespace {

// T_a(t) c_a - T_b(t) c_b: the joint seen from both rigid sides must coincide.
struct RigidRigidResidual {
  RigidRigidResidual(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) : a_(a), b_(b) {}
  template <typename T>
  bool operator()(const T* ca, const T* cb, T* r) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> pa(ca), pb(cb);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(r);
    out = (a_.linear().cast<T>() * pa + a_.translation().cast<T>()) -
          (b_.linear().cast<T>() * pb + b_.translation().cast<T>());
    return true;
  }
  Eigen::Isometry3d a_, b_;
};

// |T_a(t) c_a - x_i(t)| - r_i (Kirk et al. 2005, with the joint carried by the rigid side).
struct RigidDistanceResidual {
  RigidDistanceResidual(const Eigen::Isometry3d& a, const Eigen::Vector3d& x) : a_(a), x_(x) {}
  template <typename T>
  bool operator()(const T* ca, const T* radius, T* r) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> pa(ca);
    const Eigen::Matrix<T, 3, 1> d =
        a_.linear().cast<T>() * pa + a_.translation().cast<T>() - x_.cast<T>();
    r[0] = d.norm() - radius[0];
    return true;
  }
  Eigen::Isometry3d a_;
  Eigen::Vector3d x_;
};

// |p(t) - x_i(t)| - r_i (Kirk et al. 2005).
struct DistanceResidual {
  explicit DistanceResidual(const Eigen::Vector3d& x) : x_(x) {}
  template <typename T>
  bool operator()(const T* p, const T* radius, T* r) const {
    const Eigen::Matrix<T, 3, 1> d = Eigen::Map<const Eigen::Matrix<T, 3, 1>>(p) - x_.cast<T>();
    r[0] = d.norm() - radius[0];
    return true;
  }
  Eigen::Vector3d x_;
};

// Markers of `bone` seen in frame f.
int VisibleCount(const LabelledSequence& s, const BoneMotion& bone, int f) {
  int n = 0;
  for (int m : bone.markers) n += s.present(m, f);
  return n;
}

bool Centroid(const LabelledSequence& s, const BoneMotion& bone, int f, Eigen::Vector3d* c) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int m : bone.markers)
    if (s.present(m, f)) {
      sum += s.positions[m][f];
      ++n;
    }
  if (n == 0) return false;
  *c = sum / n;
  return true;
}

// Whether frame f constrains the joint between a and b.
bool Usable(const LabelledSequence& s, const BoneMotion& a, const BoneMotion& b, int f) {
  if (a.rigid && b.rigid) return a.valid[f] && b.valid[f];
  if (a.rigid) return a.valid[f] && VisibleCount(s, b, f) > 0;
  if (b.rigid) return b.valid[f] && VisibleCount(s, a, f) > 0;
  return VisibleCount(s, a, f) + VisibleCount(s, b, f) >= 3;
}

bool Feasible(const BoneMotion& a, const BoneMotion& b) {
  if (a.rigid || b.rigid) return !a.markers.empty() && !b.markers.empty();
  // Kirk's cost needs four markers: with three, every frame fits any radii exactly.
  return a.markers.size() + b.markers.size() >= 4;
}

// Where b is relative to the rigid bone a in frame f, as one point of a 9-dimensional pose space:
// b's frame (origin and two axis tips) when b is rigid, else its first three markers (a missing
// one at the centroid of those seen). False when f shows neither.
bool RelativePose(const LabelledSequence& s, const BoneMotion& a, const BoneMotion& b, int f,
                  Eigen::Matrix<double, 9, 1>* x) {
  if (!a.valid[f]) return false;
  const Eigen::Isometry3d a_from_world = a.world_from_local[f].inverse();
  x->setZero();
  if (b.rigid) {
    if (!b.valid[f]) return false;
    const Eigen::Isometry3d rel = a_from_world * b.world_from_local[f];
    for (int k = 0; k < 3; ++k)
      x->segment<3>(3 * k) = rel * (k == 0 ? Eigen::Vector3d::Zero()
                                           : Eigen::Vector3d(0.1 * Eigen::Vector3d::Unit(k - 1)));
    return true;
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int n = 0;
  for (int m : b.markers)
    if (s.present(m, f)) {
      centroid += a_from_world * s.positions[m][f];
      ++n;
    }
  if (n == 0) return false;
  centroid /= n;
  for (size_t k = 0; k < std::min<size_t>(3, b.markers.size()); ++k)
    x->segment<3>(3 * k) =
        s.present(b.markers[k], f) ? a_from_world * s.positions[b.markers[k]][f] : centroid;
  return true;
}

// The frames of `candidates` in which the joint of a and b is away from where it rests. A gym
// motion moves each joint for a few seconds and holds it the rest of the time; in the held
// frames the soft tissue still turns the bones' frames a little, and a centre fixed in a frame
// that only turns by noise is best placed at that frame's origin: the held frames pull the
// solution there (errors in the variables), the more the longer the joint rests. The rest pose
// is the median relative pose; frames nearer to it than `rest_range_fraction` of the joint's
// range (the 95th percentile of the distances) are left out, unless fewer than
// `min_moving_frames` would remain.
std::vector<int> MovingFrames(const LabelledSequence& s, const BoneMotion& a, const BoneMotion& b,
                              const std::vector<int>& candidates,
                              const JointEstimationOptions& o) {
  const BoneMotion& ref = a.rigid ? a : b;
  const BoneMotion& other = a.rigid ? b : a;
  // A lone marker gives one distance per frame: its held frames pin a point of its sphere, and
  // its sphere fit needs them.
  if (!ref.rigid || o.rest_range_fraction <= 0 || (!other.rigid && other.markers.size() < 2))
    return candidates;
  std::vector<int> frames;
  std::vector<Eigen::Matrix<double, 9, 1>> poses;
  Eigen::Matrix<double, 9, 1> x;
  for (int f : candidates)
    if (RelativePose(s, ref, other, f, &x)) {
      frames.push_back(f);
      poses.push_back(x);
    }
  if (static_cast<int>(frames.size()) <= o.min_moving_frames) return candidates;
  // Component-wise median: robust to the few seconds of motion.
  Eigen::Matrix<double, 9, 1> rest;
  std::vector<double> values(poses.size());
  for (int k = 0; k < 9; ++k) {
    for (size_t i = 0; i < poses.size(); ++i) values[i] = poses[i][k];
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    rest[k] = values[values.size() / 2];
  }
  std::vector<double> distance(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) distance[i] = (poses[i] - rest).norm();
  values = distance;
  const size_t q = static_cast<size_t>(0.95 * (values.size() - 1));
  std::nth_element(values.begin(), values.begin() + q, values.end());
  const double threshold = o.rest_range_fraction * values[q];
  std::vector<int> moving;
  for (size_t i = 0; i < frames.size(); ++i)
    if (distance[i] > threshold) moving.push_back(frames[i]);
  return static_cast<int>(moving.size()) >= o.min_moving_frames ? moving : candidates;
}

// Solves the joint's constants (and per-frame positions for Kirk/Kirk) on `frames`.
class JointProblem {
 public:
  JointProblem(const LabelledSequence& s, const BoneMotion& a, const BoneMotion& b,
               const JointEstimationOptions& o)
      : s_(s), a_(a), b_(b), o_(o) {}

  JointEstimate Solve(const std::vector<int>& frames, const JointEstimate* initial,
                      bool robust, bool per_frame_output);

 private:
  void Initialise(const std::vector<int>& frames, const JointEstimate* initial);
  void AddSide(ceres::Problem* problem, const BoneMotion& side, double* centre,
               std::vector<double>* radii, int f, double* joint, const BoneMotion* other,
               double* other_centre, ceres::LossFunction* loss);
  double Cost(const std::vector<int>& frames) const;
  Eigen::Vector3d JointAt(int f, int frame_slot) const;

  const LabelledSequence& s_;
  const BoneMotion& a_;
  const BoneMotion& b_;
  const JointEstimationOptions& o_;
  Eigen::Vector3d ca_ = Eigen::Vector3d::Zero(), cb_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d prior_a_ = Eigen::Vector3d::Zero(), prior_b_ = Eigen::Vector3d::Zero();
  std::vector<double> ra_, rb_;
  // Kirk/Kirk only: the joint per used frame, and the prior (point between the bones).
  std::vector<Eigen::Vector3d> p_, mid_;
};

void JointProblem::Initialise(const std::vector<int>& frames, const JointEstimate* initial) {
  mid_.assign(frames.size(), Eigen::Vector3d::Zero());
  Eigen::Vector3d sum_a = Eigen::Vector3d::Zero(), sum_b = Eigen::Vector3d::Zero();
  int na = 0, nb = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    Eigen::Vector3d c1, c2;
    const bool h1 = Centroid(s_, a_, f, &c1), h2 = Centroid(s_, b_, f, &c2);
    mid_[i] = h1 && h2 ? 0.5 * (c1 + c2) : (h1 ? c1 : c2);
    if (a_.rigid && a_.valid[f]) {
      sum_a += a_.world_from_local[f].inverse() * mid_[i];
      ++na;
    }
    if (b_.rigid && b_.valid[f]) {
      sum_b += b_.world_from_local[f].inverse() * mid_[i];
      ++nb;
    }
  }
  prior_a_ = na ? Eigen::Vector3d(sum_a / na) : Eigen::Vector3d::Zero();
  prior_b_ = nb ? Eigen::Vector3d(sum_b / nb) : Eigen::Vector3d::Zero();
  ca_ = initial ? initial->centre_in_a : prior_a_;
  cb_ = initial ? initial->centre_in_b : prior_b_;
  p_.assign(frames.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < frames.size(); ++i) p_[i] = JointAt(frames[i], static_cast<int>(i));
  if (!a_.rigid && !b_.rigid) p_ = mid_;
  auto radii = [&](const BoneMotion& side, const std::vector<double>* given) {
    std::vector<double> r(side.markers.size(), 0.1);
    if (given && given->size() == r.size()) return *given;
    for (size_t k = 0; k < side.markers.size(); ++k) {
      double sum = 0;
      int n = 0;
      for (size_t i = 0; i < frames.size(); ++i)
        if (s_.present(side.markers[k], frames[i])) {
          sum += (p_[i] - s_.positions[side.markers[k]][frames[i]]).norm();
          ++n;
        }
      if (n) r[k] = sum / n;
    }
    return r;
  };
  if (!a_.rigid) ra_ = radii(a_, initial ? &initial->radius_a : nullptr);
  if (!b_.rigid) rb_ = radii(b_, initial ? &initial->radius_b : nullptr);
  if (initial && !a_.rigid && !b_.rigid) {
    // Per-frame start: a few Gauss-Newton steps on the distances with the radii fixed.
    for (size_t i = 0; i < frames.size(); ++i) {
      Eigen::Vector3d p = p_[i];
      for (int it = 0; it < 8; ++it) {
        Eigen::Matrix3d jtj = 1e-6 * Eigen::Matrix3d::Identity();
        Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
        auto add = [&](const BoneMotion& side, const std::vector<double>& r) {
          for (size_t k = 0; k < side.markers.size(); ++k) {
            if (!s_.present(side.markers[k], frames[i])) continue;
            const Eigen::Vector3d d = p - s_.positions[side.markers[k]][frames[i]];
            const double len = std::max(d.norm(), 1e-9);
            const Eigen::Vector3d j = d / len;
            jtj += j * j.transpose();
            jtr += j * (len - r[k]);
          }
        };
        add(a_, ra_);
        add(b_, rb_);
        p -= jtj.ldlt().solve(jtr);
      }
      if (p.allFinite() && (p - mid_[i]).norm() < 1.0) p_[i] = p;
    }
  }
}

Eigen::Vector3d JointProblem::JointAt(int f, int slot) const {
  const bool va = a_.rigid && a_.valid[f], vb = b_.rigid && b_.valid[f];
  if (va && vb) return 0.5 * (a_.world_from_local[f] * ca_ + b_.world_from_local[f] * cb_);
  if (va) return a_.world_from_local[f] * ca_;
  if (vb) return b_.world_from_local[f] * cb_;
  if (!a_.rigid && !b_.rigid && slot >= 0 && slot < static_cast<int>(p_.size())) return p_[slot];
  return MissingPoint();
}

void JointProblem::AddSide(ceres::Problem* problem, const BoneMotion& side, double* centre,
                           std::vector<double>* radii, int f, double* joint,
                           const BoneMotion* other, double* other_centre,
                           ceres::LossFunction* loss) {
  // Called for the non-rigid side: distances from the joint (carried by `other` if rigid).
  for (size_t k = 0; k < side.markers.size(); ++k) {
    const int m = side.markers[k];
    if (!s_.present(m, f)) continue;
    if (other) {
      problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<RigidDistanceResidual, 1, 3, 1>(
              new RigidDistanceResidual(other->world_from_local[f], s_.positions[m][f])),
          loss, other_centre, &(*radii)[k]);
    } else {
      problem->AddResidualBlock(new ceres::AutoDiffCostFunction<DistanceResidual, 1, 3, 1>(
                                    new DistanceResidual(s_.positions[m][f])),
                                loss, joint, &(*radii)[k]);
    }
  }
  (void)centre;
}

double JointProblem::Cost(const std::vector<int>& frames) const {
  double sq = 0;
  long long n = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    const bool va = a_.rigid && a_.valid[f], vb = b_.rigid && b_.valid[f];
    if (va && vb) {
      sq += (a_.world_from_local[f] * ca_ - b_.world_from_local[f] * cb_).squaredNorm() / 2;
      ++n;
      continue;
    }
    const Eigen::Vector3d p = JointAt(f, static_cast<int>(i));
    if (!IsPresent(p)) continue;
    auto add = [&](const BoneMotion& side, const std::vector<double>& r) {
      for (size_t k = 0; k < side.markers.size(); ++k)
        if (s_.present(side.markers[k], f)) {
          const double e = (p - s_.positions[side.markers[k]][f]).norm() - r[k];
          sq += e * e;
          ++n;
        }
    };
    if (!a_.rigid) add(a_, ra_);
    if (!b_.rigid) add(b_, rb_);
  }
  return n ? std::sqrt(sq / n) : std::numeric_limits<double>::infinity();
}

JointEstimate JointProblem::Solve(const std::vector<int>& frames, const JointEstimate* initial,
                                  bool robust, bool per_frame_output) {
  Initialise(frames, initial);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss huber(o_.huber_m);
  ceres::LossFunction* loss = robust ? &huber : nullptr;
  const bool kirk_kirk = !a_.rigid && !b_.rigid;
  int used = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    if (!Usable(s_, a_, b_, f)) continue;
    ++used;
    if (a_.rigid && b_.rigid) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RigidRigidResidual, 3, 3, 3>(
                                   new RigidRigidResidual(a_.world_from_local[f],
                                                          b_.world_from_local[f])),
                               loss, ca_.data(), cb_.data());
    } else if (a_.rigid) {
      AddSide(&problem, b_, nullptr, &rb_, f, nullptr, &a_, ca_.data(), loss);
    } else if (b_.rigid) {
      AddSide(&problem, a_, nullptr, &ra_, f, nullptr, &b_, cb_.data(), loss);
    } else {
      AddSide(&problem, a_, nullptr, &ra_, f, p_[i].data(), nullptr, nullptr, loss);
      AddSide(&problem, b_, nullptr, &rb_, f, p_[i].data(), nullptr, nullptr, loss);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorResidual, 3, 3>(
                                   new PriorResidual(mid_[i], o_.prior_weight)),
                               nullptr, p_[i].data());
    }
  }
  JointEstimate out;
  out.bone_a = -1;
  out.frames_used = used;
  out.feasible = Feasible(a_, b_) && used >= 6;
  if (!out.feasible) {
    out.cost_m = std::numeric_limits<double>::infinity();
    return out;
  }
  const double w = o_.prior_weight * std::sqrt(static_cast<double>(used));
  if (a_.rigid)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PriorResidual, 3, 3>(new PriorResidual(prior_a_, w)),
        nullptr, ca_.data());
  if (b_.rigid)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PriorResidual, 3, 3>(new PriorResidual(prior_b_, w)),
        nullptr, cb_.data());
  ceres::Solver::Options options;
  options.max_num_iterations = o_.max_iterations;
  options.linear_solver_type = kirk_kirk ? ceres::DENSE_SCHUR : ceres::DENSE_QR;
  options.logging_type = ceres::SILENT;
  options.num_threads = 1;
  if (kirk_kirk) {
    auto* ordering = new ceres::ParameterBlockOrdering;
    for (auto& p : p_)
      if (problem.HasParameterBlock(p.data())) ordering->AddElementToGroup(p.data(), 0);
    for (auto& r : ra_)
      if (problem.HasParameterBlock(&r)) ordering->AddElementToGroup(&r, 1);
    for (auto& r : rb_)
      if (problem.HasParameterBlock(&r)) ordering->AddElementToGroup(&r, 1);
    options.linear_solver_ordering.reset(ordering);
  }
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.centre_in_a = ca_;
  out.centre_in_b = cb_;
  out.radius_a = ra_;
  out.radius_b = rb_;
  // The cost per degree of freedom left over: Kirk's formulation with few markers has almost as
  // many unknowns (a joint per frame) as residuals, and would otherwise look cheap for any pair.
  const double residuals = static_cast<double>(problem.NumResiduals()) -
                           (kirk_kirk ? 3.0 * used : 0.0) - (a_.rigid ? 3 : 0) - (b_.rigid ? 3 : 0);
  const double parameters = (a_.rigid ? 3.0 : ra_.size()) + (b_.rigid ? 3.0 : rb_.size()) +
                            (kirk_kirk ? 3.0 * used : 0.0);
  const double data_residuals = residuals;
  const double dof = data_residuals - parameters;
  out.cost_m = Cost(frames);
  if (dof <= 0) out.cost_m = std::numeric_limits<double>::infinity();
  else out.cost_m *= std::sqrt(data_residuals / dof);
  // A joint farther than an arm's length from a marker of its bones is no anatomical joint.
  for (const auto* radii : {&ra_, &rb_})
    for (double r : *radii)
      if (!(std::abs(r) < 0.6)) out.cost_m = std::numeric_limits<double>::infinity();
  if (per_frame_output) {
    out.world.assign(s_.frame_count, MissingPoint());
    for (size_t i = 0; i < frames.size(); ++i)
      if (Usable(s_, a_, b_, frames[i]))
        out.world[frames[i]] = JointAt(frames[i], static_cast<int>(i));
  }
  return out;
}

}  // namespace

JointEstimate SolveJoint(const LabelledSequence& sequence, const BoneMotion& a, const BoneMotion& b,
                         const std::vector<int>& frames, const JointEstimationOptions& options,
                         const JointEstimate* initial) {
  JointProblem problem(sequence, a, b, options);
  return problem.Solve(frames, initial, false, false);
}

JointEstimate SolveJointAllFrames(const LabelledSequence& sequence, const BoneMotion& a,
                                  const BoneMotion& b, const JointEstimationOptions& options,
                                  const JointEstimate& initial) {
  std::vector<int> frames;
  const bool kirk_kirk = !a.rigid && !b.rigid;
  // Kirk/Kirk has a joint position per frame, so every frame is solved; otherwise the constants
  // can be estimated on a stride and the positions follow from the bone transforms.
  const int stride = kirk_kirk ? 1 : std::max(1, options.frame_stride);
  for (int f = 0; f < sequence.frame_count; f += stride) frames.push_back(f);
  if (!kirk_kirk) frames = MovingFrames(sequence, a, b, frames, options);
  JointProblem problem(sequence, a, b, options);
  JointEstimate out = problem.Solve(frames, &initial, true, true);
  if (!kirk_kirk && out.feasible) {
    // Fill the frames between the stride and those left out from the bone transforms.
    for (int f = 0; f < sequence.frame_count; ++f) {
      if (IsPresent(out.world[f]) || !Usable(sequence, a, b, f)) continue;
      const bool va = a.rigid && a.valid[f], vb = b.rigid && b.valid[f];
      if (va && vb)
        out.world[f] = 0.5 * (a.world_from_local[f] * out.centre_in_a +
                              b.world_from_local[f] * out.centre_in_b);
      else if (va)
        out.world[f] = a.world_from_local[f] * out.centre_in_a;
      else if (vb)
        out.world[f] = b.world_from_local[f] * out.centre_in_b;
    }
  }
  out.bone_a = initial.bone_a;
  out.bone_b = initial.bone_b;
  return out;
}

std::vector<int> SampleFrames(const LabelledSequence& sequence, int count, uint64_t seed) {
  std::vector<int> frames;
  const int n = sequence.frame_count;
  if (n == 0 || count <= 0) return frames;
  count = std::min(count, n);
  std::mt19937_64 rng(seed);
  for (int i = 0; i < count; ++i) {
    const int lo = static_cast<int>(static_cast<long long>(i) * n / count);
    const int hi = std::max(lo, static_cast<int>(static_cast<long long>(i + 1) * n / count) - 1);
    // Of a few random candidates in the slice, the one that shows the most markers.
    int best = lo, best_seen = -1;
    for (int c = 0; c < 4; ++c) {
      const int f = std::uniform_int_distribution<int>(lo, hi)(rng);
      int seen = 0;
      for (int m = 0; m < sequence.marker_count(); ++m) seen += sequence.present(m, f);
      if (seen > best_seen) {
        best_seen = seen;
        best = f;
      }
    }
    frames.push_back(best);
  }
  return frames;
}

namespace {

// The common samples that constrain the joint of a and b; when too few of them show both bones,
// samples spread over the frames that do.
std::vector<int> PairSamples(const LabelledSequence& sequence, const BoneMotion& a,
                             const BoneMotion& b, const std::vector<int>& samples, int want) {
  std::vector<int> frames;
  for (int f : samples)
    if (Usable(sequence, a, b, f)) frames.push_back(f);
  if (static_cast<int>(frames.size()) >= want / 2) return frames;
  std::vector<int> usable;
  for (int f = 0; f < sequence.frame_count; ++f)
    if (Usable(sequence, a, b, f)) usable.push_back(f);
  frames.clear();
  want = std::min<int>(want, static_cast<int>(usable.size()));
  for (int i = 0; i < want; ++i) frames.push_back(usable[static_cast<size_t>(i) * usable.size() / want]);
  return frames;
}

// Samples for the joint of the rigid bone `a` and bone `b` that span their relative motion:
// farthest-point sampling over the frames that constrain the joint, in the space of b's pose in
// a's frame. A gym motion exercises one joint group at a time, so frames spread evenly over the
// sequence may show a wrist or an ankle moving in only one or two of them.
std::vector<int> DiverseSamples(const LabelledSequence& s, const BoneMotion& a, const BoneMotion& b,
                                int want) {
  std::vector<int> usable;
  for (int f = 0; f < s.frame_count; ++f)
    if (Usable(s, a, b, f)) usable.push_back(f);
  const size_t step = std::max<size_t>(1, usable.size() / 800);
  std::vector<int> frames;
  std::vector<Eigen::Matrix<double, 9, 1>> features;
  Eigen::Matrix<double, 9, 1> pose;
  for (size_t i = 0; i < usable.size(); i += step) {
    if (!RelativePose(s, a, b, usable[i], &pose)) continue;
    frames.push_back(usable[i]);
    features.push_back(pose);
  }
  std::vector<int> out;
  if (frames.empty()) return out;
  Eigen::Matrix<double, 9, 1> mean = Eigen::Matrix<double, 9, 1>::Zero();
  for (const auto& x : features) mean += x;
  mean /= static_cast<double>(features.size());
  std::vector<double> nearest(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) nearest[i] = (features[i] - mean).squaredNorm();
  for (int k = 0; k < want && k < static_cast<int>(frames.size()); ++k) {
    const size_t pick = std::max_element(nearest.begin(), nearest.end()) - nearest.begin();
    out.push_back(frames[pick]);
    for (size_t i = 0; i < frames.size(); ++i)
      nearest[i] = std::min(nearest[i], (features[i] - features[pick]).squaredNorm());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// How far the markers of `b` move relative to the rigid bone `a` on `frames`: the RMS distance
// of their positions in a's frame from their mean, averaged over b's markers (metres).
double RelativeMotion(const LabelledSequence& s, const BoneMotion& a, const BoneMotion& b,
                      const std::vector<int>& frames) {
  double total = 0;
  int counted = 0;
  for (int m : b.markers) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double sq = 0;
    int n = 0;
    for (int f : frames)
      if (a.valid[f] && s.present(m, f)) {
        const Eigen::Vector3d local = a.world_from_local[f].inverse() * s.positions[m][f];
        sum += local;
        sq += local.squaredNorm();
        ++n;
      }
    if (n < 2) continue;
    const Eigen::Vector3d mean = sum / n;
    total += std::sqrt(std::max(0.0, sq / n - mean.squaredNorm()));
    ++counted;
  }
  return counted ? total / counted : 0;
}

// Spread (RMS, radians) of the rotations of b relative to a about their first common frame,
// along the main axis (returned) and the second one (`second`); `axis` the main axis in a's
// frame. -1 when the bones share too few frames.
double RotationSpread(const BoneMotion& fa, const BoneMotion& fb, double* second,
                      Eigen::Vector3d* axis) {
  std::vector<int> frames;
  for (int f = 0; f < static_cast<int>(fa.valid.size()); ++f)
    if (fa.valid[f] && fb.valid[f]) frames.push_back(f);
  if (frames.size() < 20) return -1;
  const size_t step = std::max<size_t>(1, frames.size() / 400);
  const Eigen::Matrix3d ref = fa.world_from_local[frames[0]].linear().transpose() *
                              fb.world_from_local[frames[0]].linear();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  int n = 0;
  for (size_t i = 0; i < frames.size(); i += step) {
    const int f = frames[i];
    const Eigen::Matrix3d rel =
        fa.world_from_local[f].linear().transpose() * fb.world_from_local[f].linear();
    const Eigen::Vector3d v =
        model::RotationVectorFromQuaternion(Eigen::Quaterniond(rel * ref.transpose()));
    scatter += v * v.transpose();
    ++n;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter / n);
  if (second) *second = std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
  if (axis) *axis = eig.eigenvectors().col(2);
  return std::sqrt(std::max(0.0, eig.eigenvalues()(2)));
}

}  // namespace

// A hinge's Gauss-Newton matrix has one small eigenvalue (any point of its axis keeps the
// distances), a ball joint's none. Uses the child's markers only, never a frame built from this
// joint's own centre.
double FreeDirection(const LabelledSequence& s, const BoneMotion& parent,
                     const std::vector<int>& child_markers, const Eigen::Vector3d& centre,
                     Eigen::Vector3d* axis) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  int used = 0;
  for (int m : child_markers) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    int n = 0;
    for (int f = 0; f < s.frame_count; ++f) {
      if (!parent.valid[f] || !s.present(m, f)) continue;
      const Eigen::Vector3d d = centre - parent.world_from_local[f].inverse() * s.positions[m][f];
      if (d.norm() < 1e-6) continue;
      const Eigen::Vector3d g = d.normalized();
      sum += g;
      outer += g * g.transpose();
      ++n;
    }
    if (n < 20) continue;
    const Eigen::Vector3d mean = sum / n;
    h += outer / n - mean * mean.transpose();
    ++used;
  }
  if (used == 0) return -1;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(h);
  *axis = eig.eigenvectors().col(0);
  return std::sqrt(std::max(0.0, eig.eigenvalues()(0)) / std::max(1e-12, eig.eigenvalues()(1)));
}

namespace {

// Whether the markers' centroid of a child without a joint of its own stands for its far end on
// the limb's long axis, seen in the child's frame (its shape's origin is that centroid) from the
// hinge axis through `centre` along `axis`: every marker lies within `max_angle_rad` of the
// centroid's direction from the axis, and the centroid lies farther from the axis than the
// markers spread about it. A forearm's markers (one on the forearm, two either side of the
// wrist) all reach away from the elbow, their centroid on the line to the wrist. A foot's do
// not: its heel lies behind the ankle's axis and its toes in front, and its centroid, forward of
// the shank and beside its line, is no point of the limb's line (placed by it, the studio's
// right ankle came 11.8 mm off).
bool CentroidOnTheLimbAxis(const BoneMotion& child, const Eigen::Vector3d& centre,
                           const Eigen::Vector3d& axis, double max_angle_rad) {
  auto radial = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d d = p - centre;
    return Eigen::Vector3d(d - d.dot(axis) * axis);
  };
  const Eigen::Vector3d reach = radial(Eigen::Vector3d::Zero());
  if (child.shape.size() < 2 || reach.norm() < 1e-6) return false;
  double spread = 0;
  for (const Eigen::Vector3d& p : child.shape) {
    const Eigen::Vector3d r = radial(p);
    if (r.norm() < 1e-6 || r.dot(reach) < std::cos(max_angle_rad) * r.norm() * reach.norm())
      return false;
    spread += p.squaredNorm();
  }
  return reach.norm() > std::sqrt(spread / child.shape.size());
}

// A hinge (knee, elbow) fits any centre on its axis; the data fix the axis, not the point on it.
// A joint is taken for a hinge when the child's markers leave its centre free along one
// direction and that direction is its main rotation axis (FreeDirection; the spread of the
// rotations alone cannot tell a knee seen through soft tissue from a hip that mostly flexed).
// Where it has a parent joint P and one child joint D, its centre goes to the point of the axis
// nearest the line P-D: the axis is perpendicular to the plane the limb bends in, and hip, knee
// and ankle centres lie in that plane (the leg's mechanical axis), straight or bent. A child
// without a joint of its own lends its markers' centroid for D where that centroid is on the
// limb's long axis (CentroidOnTheLimbAxis: a forearm's, not a foot's); elsewhere the centre is
// left where the fit put it.
void PlaceHingeCentres(const LabelledSequence& s, const std::vector<BoneMotion>& bones,
                       const std::vector<BoneMotion>& frame_of, const JointEstimationOptions& o,
                       GrownStructure* out) {
  auto& joints = out->joints;
  for (size_t k = 0; k < joints.size(); ++k) {
    const int a = joints[k].bone_a, b = joints[k].bone_b;
    const BoneMotion& fa = frame_of[a];
    const BoneMotion& fb = frame_of[b];
    if (!fa.rigid || !fb.rigid) continue;
    const double s0 = RotationSpread(fa, fb, nullptr, nullptr);
    joints[k].rotation_rad = s0;
    int proximal = -1, distal = -1, distal_count = 0;
    for (size_t q = 0; q < joints.size(); ++q) {
      if (joints[q].bone_b == a) proximal = static_cast<int>(q);
      if (joints[q].bone_a == b) {
        distal = static_cast<int>(q);
        ++distal_count;
      }
    }
    // A child without a joint of its own (a forearm without a hand) has its far end where its
    // markers' centroid is, when that centroid is on the limb's long axis (checked below).
    const bool leaf = distal_count == 0;
    if (proximal < 0 || distal_count > 1 || (leaf && (!o.place_leaf_hinges || !bones[b].rigid)))
      continue;
    std::vector<int> frames;
    for (int f = 0; f < static_cast<int>(fa.valid.size()); ++f)
      if (fa.valid[f] && fb.valid[f]) frames.push_back(f);
    if (frames.size() < 20) continue;
    // The solved centre in a's present frame (a may have gained virtual markers since).
    Eigen::Vector3d solved = Eigen::Vector3d::Zero();
    int seen = 0;
    for (int f : frames)
      if (IsPresent(joints[k].world[f])) {
        solved += fa.world_from_local[f].inverse() * joints[k].world[f];
        ++seen;
      }
    if (seen < 20) continue;
    solved /= seen;
    Eigen::Vector3d u = Eigen::Vector3d::UnitX();
    const double freedom = FreeDirection(s, fa, bones[b].markers, solved, &u);
    Eigen::Vector3d u_rot = Eigen::Vector3d::UnitX();
    RotationSpread(fa, fb, nullptr, &u_rot);
    // A hinge leaves its centre free along its rotation axis; a ball joint that mostly swung
    // about one axis (a hip in a gym motion) may have a weak direction, but not that one.
    if (s0 < 0.15 || freedom < 0 || freedom > o.hinge_ratio ||
        std::abs(u.dot(u_rot)) < std::cos(o.hinge_axis_tolerance_rad))
      continue;
    // The point of the axis solved + s u nearest the line P-D, averaged over every frame where
    // all three are known. A hinge's axis is perpendicular to the plane of its limb, and the
    // line P-D lies in that plane however far the limb is bent, so every frame points at the
    // same place; each frame is weighted by sin^2 of the angle between the axis and the line
    // (a line nearly along the axis says nothing). Only the straightest frames (a limb bent
    // less than its centre's offset) were used before: 62-433 frames of wobble left the studio's
    // elbows 4-7 mm high along the axis, every frame 1-2 mm.
    const auto& wp = joints[proximal].world;
    const auto& wc = joints[k].world;
    // The axis in b's frame too: a child with markers enough for a frame of its own (a forearm)
    // turns it with less soft-tissue noise than a parent framed by two markers and joints.
    Eigen::Vector3d u_b = Eigen::Vector3d::Zero();
    Eigen::Vector3d solved_b = Eigen::Vector3d::Zero();
    for (int f : frames) {
      const Eigen::Isometry3d b_from_world = fb.world_from_local[f].inverse();
      u_b += b_from_world.linear() * (fa.world_from_local[f].linear() * u);
      solved_b += b_from_world * (fa.world_from_local[f] * solved);
    }
    const bool child_turns = bones[b].rigid && u_b.norm() > 0.5 * frames.size();
    u_b.normalize();
    solved_b /= static_cast<double>(frames.size());
    if (leaf && !CentroidOnTheLimbAxis(fb, solved_b, u_b, o.max_leaf_marker_angle_rad)) continue;
    // The far end per frame: the child's joint, or a leaf's markers' centroid (its shape's
    // origin, carried by its frame).
    auto far_end = [&](int f) -> Eigen::Vector3d {
      if (!leaf) return joints[distal].world[f];
      if (!fb.valid[f]) return MissingPoint();
      return fb.world_from_local[f].translation();
    };
    double shift_sum = 0, weight_sum = 0;
    for (int f : frames) {
      const Eigen::Vector3d wd = far_end(f);
      if (!IsPresent(wp[f]) || !IsPresent(wc[f]) || !IsPresent(wd)) continue;
      const Eigen::Isometry3d local = fa.world_from_local[f].inverse();
      const Eigen::Vector3d p = local * wp[f], d2 = local * wd - p;
      const Eigen::Vector3d w0 = solved - p;
      const double bb = u.dot(d2), cc = d2.dot(d2), dd = u.dot(w0), ee = d2.dot(w0);
      const double denom = cc - bb * bb;
      if (cc < 1e-6 || denom < o.min_hinge_line_angle_sin2 * cc) continue;
      const double weight = denom / cc;
      shift_sum += weight * (bb * ee - cc * dd) / denom;
      weight_sum += weight;
    }
    if (weight_sum <= 0) continue;
    const Eigen::Vector3d target = solved + std::clamp(shift_sum / weight_sum,
                                                       -o.max_hinge_shift_m,
                                                       o.max_hinge_shift_m) * u;
    // The solved centre moves by `shift` along u, from where it was in each frame.
    const double shift = (target - solved).dot(u);
    for (int f = 0; f < static_cast<int>(wc.size()); ++f) {
      if (!IsPresent(joints[k].world[f])) continue;
      if (child_turns && fb.valid[f])
        joints[k].world[f] += shift * (fb.world_from_local[f].linear() * u_b);
      else if (fa.valid[f])
        joints[k].world[f] += shift * (fa.world_from_local[f].linear() * u);
    }
    joints[k].centre_in_a += shift * u;
    joints[k].hinge = true;
  }
}

// The joint of a rigid bone and a sparse one solved again with the rigid bone's pose free in each
// frame about its fit (frame_noise_joint.h), on the frames where the joint moves.
void RefineForFrameNoise(const LabelledSequence& work, const BoneMotion& rigid,
                         const BoneMotion& sparse, const JointEstimationOptions& options,
                         Eigen::Vector3d* centre, std::vector<double>* radius,
                         std::vector<Eigen::Vector3d>* world) {
  std::vector<int> all(work.frame_count);
  std::iota(all.begin(), all.end(), 0);
  const FrameNoiseJoint refined =
      SolveJointWithFrameNoise(work, rigid, sparse, MovingFrames(work, rigid, sparse, all, options),
                               *centre, *radius, options);
  if (!refined.converged) return;
  *centre = refined.centre;
  *radius = refined.radius;
  for (size_t f = 0; f < world->size(); ++f)
    if (IsPresent((*world)[f]) && rigid.valid[f]) (*world)[f] = rigid.world_from_local[f] * *centre;
}

bool IsLeaf(const GrownStructure& structure, int bone) {
  return std::none_of(structure.joints.begin(), structure.joints.end(),
                      [&](const JointEstimate& j) { return j.bone_a == bone; });
}

}  // namespace

// A rigid leaf bone attached to a bone of one or two markers (a foot to a shin): the parent's
// frame is built from joint centres found before (the shin's from its knee), whose errors would
// bend it, and no limb line places the joint. The centre is solved again fixed in the child's
// own frame, at constant distances from the parent's own markers.
void ChildCarriesLeafJoints(const LabelledSequence& work, const std::vector<BoneMotion>& bones,
                            const JointEstimationOptions& options, GrownStructure* out) {
  for (JointEstimate& joint : out->joints) {
    const int ba = joint.bone_a, bb = joint.bone_b;
    if (bones[ba].rigid || bones[ba].markers.size() < 2 || !bones[bb].rigid) continue;
    if (!IsLeaf(*out, bb)) continue;
    const std::vector<int> frames =
        DiverseSamples(work, bones[bb], bones[ba], options.sample_frames);
    const JointEstimate sample = SolveJoint(work, bones[ba], bones[bb], frames, options);
    if (!sample.feasible || !std::isfinite(sample.cost_m)) continue;
    JointEstimate own = SolveJointAllFrames(work, bones[ba], bones[bb], options, sample);
    if (!own.feasible || !std::isfinite(own.cost_m)) continue;
    RefineForFrameNoise(work, bones[bb], bones[ba], options, &own.centre_in_b, &own.radius_a,
                        &own.world);
    own.bone_a = ba;
    own.bone_b = bb;
    joint = std::move(own);
  }
}

// A leaf of one or two markers on a rigid bone (a hand's marker on the forearm): its joint,
// carried by the parent's frame, is solved again with that frame's noise (frame_noise_joint.h).
// Not for a sparse bone with children: its joint is the parent frame of the next (a thigh's hip
// and knee), and solved so, the studio's knees came 50-90 mm off.
void ParentCarriesLeafJoints(const LabelledSequence& work, const std::vector<BoneMotion>& bones,
                             const JointEstimationOptions& options, GrownStructure* out) {
  for (JointEstimate& joint : out->joints) {
    const int ba = joint.bone_a, bb = joint.bone_b;
    if (!bones[ba].rigid || bones[bb].rigid || !IsLeaf(*out, bb) || !joint.feasible ||
        !std::isfinite(joint.cost_m) ||
        static_cast<int>(joint.world.size()) != work.frame_count)
      continue;
    RefineForFrameNoise(work, bones[ba], bones[bb], options, &joint.centre_in_a, &joint.radius_b,
                        &joint.world);
  }
}

GrownStructure GrowStructure(const LabelledSequence& sequence,
                             const std::vector<BoneMotion>& bones,
                             const JointEstimationOptions& options, double max_cost_m) {
  const int n = static_cast<int>(bones.size());
  GrownStructure out;
  out.cost.assign(n, std::vector<double>(n, std::numeric_limits<double>::infinity()));
  if (n == 0) return out;
  LabelledSequence work = sequence;
  std::vector<BoneMotion> frame_of = bones;  // augmented once attached
  // The best-determined bone first: rigid, with the most markers.
  int root = -1;
  for (int b = 0; b < n; ++b)
    if (bones[b].rigid && (root < 0 || bones[b].markers.size() > bones[root].markers.size()))
      root = b;
  if (root < 0) {
    out.unattached.resize(n);
    std::iota(out.unattached.begin(), out.unattached.end(), 0);
    return out;
  }
  std::vector<char> in_tree(n, 0);
  in_tree[root] = 1;
  out.root = root;
  // Sample solutions of (in-tree a, outside b), computed once a has its frame.
  std::vector<std::vector<JointEstimate>> candidate(n, std::vector<JointEstimate>(n));
  std::vector<std::vector<char>> tried(n, std::vector<char>(n, 0));
  // A bone with one marker has no frame of its own: it is attached only once every bone with
  // more markers that could be its parent is in the tree (else a finger marker circling the
  // elbow axis would join the upper arm before the forearm is there to take it). It can still
  // be the parent of a rigid bone (a thigh whose knee marker clustered with the shank).
  bool leaves = false;
  std::vector<std::vector<int>> virtuals(n);
  for (int added = 1; added < n; ++added) {
    double best = std::numeric_limits<double>::infinity();
    int ba = -1, bb = -1;
    for (int a = 0; a < n; ++a) {
      if (!in_tree[a]) continue;
      for (int b = 0; b < n; ++b) {
        if (in_tree[b] || (!leaves && bones[b].markers.size() < 2)) continue;
        if (!frame_of[a].rigid && !bones[b].rigid) continue;
        if (!tried[a][b]) {
          tried[a][b] = 1;
          const BoneMotion& rigid = frame_of[a].rigid ? frame_of[a] : bones[b];
          const BoneMotion& other = frame_of[a].rigid ? bones[b] : frame_of[a];
          const std::vector<int> frames = DiverseSamples(work, rigid, other, options.sample_frames);
          JointEstimate j = SolveJoint(work, frame_of[a], bones[b], frames, options);
          j.bone_a = a;
          j.bone_b = b;
          if (j.feasible && !other.rigid) {
            // A sphere fit is only evidence when the markers sweep over it: a marker that barely
            // moves relative to a fits any sphere.
            const double motion = RelativeMotion(work, rigid, other, frames);
            const double ratio = options.min_relative_motion_m / std::max(motion, 1e-6);
            if (ratio > 1) j.cost_m *= ratio * ratio;
          }
          out.cost[a][b] = out.cost[b][a] = j.feasible ? j.cost_m
                                                       : std::numeric_limits<double>::infinity();
          candidate[a][b] = std::move(j);
        }
        if (out.cost[a][b] < best) {
          best = out.cost[a][b];
          ba = a;
          bb = b;
        }
      }
    }
    if (ba < 0 || best > max_cost_m) {
      if (leaves) break;
      leaves = true;
      --added;
      continue;
    }
    in_tree[bb] = 1;
    JointEstimate joint = SolveJointAllFrames(work, frame_of[ba], bones[bb], options,
                                              candidate[ba][bb]);
    out.sample_costs.push_back(best);
    // Each side without a frame of its own gets the joint centre as one more point.
    for (int side : {ba, bb}) {
      if (bones[side].rigid) continue;
      work.positions.push_back(joint.world);
      virtuals[side].push_back(work.marker_count() - 1);
      std::vector<int> markers = bones[side].markers;
      markers.insert(markers.end(), virtuals[side].begin(), virtuals[side].end());
      frame_of[side] = EstimateBoneMotion(work, markers);
      std::fill(tried[side].begin(), tried[side].end(), 0);
    }
    out.joints.push_back(std::move(joint));
  }
  for (int b = 0; b < n; ++b)
    if (!in_tree[b]) out.unattached.push_back(b);
  if (options.child_carries_joint) ChildCarriesLeafJoints(work, bones, options, &out);
  ParentCarriesLeafJoints(work, bones, options, &out);
  PlaceHingeCentres(sequence, bones, frame_of, options, &out);
  return out;
}

SkeletonStructure FindStructure(const LabelledSequence& sequence,
                                const std::vector<BoneMotion>& bones,
                                const JointEstimationOptions& options) {
  const int n = static_cast<int>(bones.size());
  SkeletonStructure out;
  out.cost.assign(n, std::vector<double>(n, std::numeric_limits<double>::infinity()));
  std::vector<std::vector<JointEstimate>> solved(n, std::vector<JointEstimate>(n));
  const std::vector<int> samples = SampleFrames(sequence, options.sample_frames, options.seed);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      if (!Feasible(bones[a], bones[b])) continue;
      const std::vector<int> frames =
          PairSamples(sequence, bones[a], bones[b], samples, options.sample_frames);
      JointEstimate j = SolveJoint(sequence, bones[a], bones[b], frames, options);
      j.bone_a = a;
      j.bone_b = b;
      if (j.feasible) out.cost[a][b] = out.cost[b][a] = j.cost_m;
      solved[a][b] = std::move(j);
    }
  // Prim's minimum spanning tree from the bone with the most markers.
  if (n == 0) return out;
  int start = 0;
  for (int b = 1; b < n; ++b)
    if (bones[b].markers.size() > bones[start].markers.size()) start = b;
  std::vector<char> in_tree(n, 0);
  in_tree[start] = 1;
  for (int added = 1; added < n; ++added) {
    double best = std::numeric_limits<double>::infinity();
    int ba = -1, bb = -1;
    for (int a = 0; a < n; ++a) {
      if (!in_tree[a]) continue;
      for (int b = 0; b < n; ++b)
        if (!in_tree[b] && out.cost[a][b] < best) {
          best = out.cost[a][b];
          ba = a;
          bb = b;
        }
    }
    if (ba < 0) break;
    in_tree[bb] = 1;
    const int lo = std::min(ba, bb), hi = std::max(ba, bb);
    out.joints.push_back(solved[lo][hi]);
  }
  return out;
}

}  // namespace mocap::calibrator
