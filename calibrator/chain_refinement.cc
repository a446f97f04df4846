#include "calibrator/chain_refinement.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "calibrator/joint_estimation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <numeric>

namespace mocap::calibrator {
namespace {

// A bone's pose in frame f is its start pose times a small motion: T(f) = S(f) [R(d) | t].
template <typename T>
Eigen::Matrix<T, 3, 1> Carry(const Eigen::Isometry3d& start, const T* motion, const T* local) {
  Eigen::Matrix<T, 3, 1> rotated;
  ceres::AngleAxisRotatePoint(motion, local, rotated.data());
  rotated += Eigen::Map<const Eigen::Matrix<T, 3, 1>>(motion + 3);
  return start.linear().cast<T>() * rotated + start.translation().cast<T>();
}

// One frame's poses of the section's bones are one parameter block of 6 per bone, so that the
// Schur solver eliminates frames one by one: `slot` picks the bone.
struct MarkerResidual {
  MarkerResidual(const Eigen::Isometry3d& start, const Eigen::Vector3d& seen, int slot)
      : start_(start), seen_(seen), slot_(slot) {}
  template <typename T>
  bool operator()(const T* poses, const T* local, T* r) const {
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(r);
    out = Carry(start_, poses + 6 * slot_, local) - seen_.cast<T>();
    return true;
  }
  Eigen::Isometry3d start_;
  Eigen::Vector3d seen_;
  int slot_;
};

// A joint between two bones of the section: its centre seen from both.
struct InnerJointResidual {
  InnerJointResidual(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, int slot_a,
                     int slot_b)
      : a_(a), b_(b), slot_a_(slot_a), slot_b_(slot_b) {}
  template <typename T>
  bool operator()(const T* poses, const T* ca, const T* cb, T* r) const {
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(r);
    out = Carry(a_, poses + 6 * slot_a_, ca) - Carry(b_, poses + 6 * slot_b_, cb);
    return true;
  }
  Eigen::Isometry3d a_, b_;
  int slot_a_, slot_b_;
};

// A joint between a bone of the section and a bone with a frame of its own (held fixed).
struct OuterJointResidual {
  OuterJointResidual(const Eigen::Isometry3d& start, const Eigen::Isometry3d& fixed, int slot)
      : start_(start), fixed_(fixed), slot_(slot) {}
  template <typename T>
  bool operator()(const T* poses, const T* c_section, const T* c_fixed, T* r) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> cf(c_fixed);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(r);
    out = Carry(start_, poses + 6 * slot_, c_section) -
        (fixed_.linear().cast<T>() * cf + fixed_.translation().cast<T>());
    return true;
  }
  Eigen::Isometry3d start_, fixed_;
  int slot_;
};

template <int N>
struct PosePrior {
  explicit PosePrior(double w) : w_(w) {}
  template <typename T>
  bool operator()(const T* poses, T* r) const {
    for (int i = 0; i < N; ++i) r[i] = T(w_) * poses[i];
    return true;
  }
  double w_;
};

struct PointPrior {
  PointPrior(const Eigen::Vector3d& target, double w) : target_(target), w_(w) {}
  template <typename T>
  bool operator()(const T* p, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(w_) * (p[k] - T(target_[k]));
    return true;
  }
  Eigen::Vector3d target_;
  double w_;
};

// The mean of a world trajectory carried into a bone's frames.
bool MeanInFrame(const BoneMotion& frames, const std::vector<Eigen::Isometry3d>& pose,
                 const std::vector<char>& valid, const std::vector<Eigen::Vector3d>& world,
                 Eigen::Vector3d* out) {
  (void)frames;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t f = 0; f < world.size(); ++f)
    if (valid[f] && IsPresent(world[f])) {
      sum += pose[f].inverse() * world[f];
      ++n;
    }
  if (n == 0) return false;
  *out = sum / n;
  return true;
}

// Start poses for every frame: the bone's frame where it has one, else the nearest frame's.
bool StartPoses(const BoneMotion& m, std::vector<Eigen::Isometry3d>* start) {
  const int n = static_cast<int>(m.valid.size());
  start->assign(n, Eigen::Isometry3d::Identity());
  int last = -1;
  std::vector<int> nearest(n, -1);
  for (int f = 0; f < n; ++f) {
    if (m.valid[f]) last = f;
    nearest[f] = last;
  }
  last = -1;
  for (int f = n - 1; f >= 0; --f) {
    if (m.valid[f]) last = f;
    if (last >= 0 && (nearest[f] < 0 || last - f < f - nearest[f])) nearest[f] = last;
  }
  for (int f = 0; f < n; ++f) {
    if (nearest[f] < 0) return false;
    (*start)[f] = m.world_from_local[nearest[f]];
  }
  return true;
}

template <int N>
ceres::CostFunction* MakePosePrior(double w) {
  return new ceres::AutoDiffCostFunction<PosePrior<N>, N, N>(new PosePrior<N>(w));
}

ceres::CostFunction* PosePriorFor(int bones, double w) {
  switch (bones) {
    case 1: return MakePosePrior<6>(w);
    case 2: return MakePosePrior<12>(w);
    case 3: return MakePosePrior<18>(w);
    default: return MakePosePrior<24>(w);
  }
}

template <typename Functor, int R, int... Sizes>
ceres::CostFunction* Dynamic(Functor* f, int pose_size) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<Functor, 4>(f);
  cost->AddParameterBlock(pose_size);
  (cost->AddParameterBlock(Sizes), ...);
  cost->SetNumResiduals(R);
  return cost;
}

// Adapters: DynamicAutoDiffCostFunction passes an array of parameter pointers.
struct DynamicMarker {
  explicit DynamicMarker(MarkerResidual r) : r_(r) {}
  template <typename T>
  bool operator()(T const* const* p, T* out) const { return r_(p[0], p[1], out); }
  MarkerResidual r_;
};
struct DynamicInner {
  explicit DynamicInner(InnerJointResidual r) : r_(r) {}
  template <typename T>
  bool operator()(T const* const* p, T* out) const { return r_(p[0], p[1], p[2], out); }
  InnerJointResidual r_;
};
struct DynamicOuter {
  explicit DynamicOuter(OuterJointResidual r) : r_(r) {}
  template <typename T>
  bool operator()(T const* const* p, T* out) const { return r_(p[0], p[1], p[2], out); }
  OuterJointResidual r_;
};

// One limb section: bones without frames of their own, connected by joints.
class Section {
 public:
  Section(const LabelledSequence& s, const std::vector<BoneMotion>& bones,
          const std::vector<int>& members, const std::vector<int>& joint_ids,
          const ChainRefinementOptions& o, std::vector<BoneMotion>* frame_of,
          std::vector<JointEstimate>* joints)
      : s_(s), bones_(bones), members_(members), joint_ids_(joint_ids), o_(o),
        frame_of_(*frame_of), joints_(*joints) {}

  bool Solve(ChainRefinementSummary* summary);

 private:
  int Slot(int bone) const {
    const auto it = std::find(members_.begin(), members_.end(), bone);
    return it == members_.end() ? -1 : static_cast<int>(it - members_.begin());
  }
  bool Start();
  void Write(const std::vector<std::vector<int>>& support);

  const LabelledSequence& s_;
  const std::vector<BoneMotion>& bones_;
  std::vector<int> members_, joint_ids_;
  const ChainRefinementOptions& o_;
  std::vector<BoneMotion>& frame_of_;
  std::vector<JointEstimate>& joints_;
  // start_[slot][f]: start pose; motion_[f]: the frame's pose block (6 per member).
  std::vector<std::vector<Eigen::Isometry3d>> start_;
  std::vector<std::vector<double>> motion_;
  // local_[slot][k]: marker k of the member in its frame; centre_[i][side] per section joint.
  std::vector<std::vector<Eigen::Vector3d>> local_;
  std::vector<std::array<Eigen::Vector3d, 2>> centre_;
};

bool Section::Start() {
  const int frames = s_.frame_count;
  start_.resize(members_.size());
  local_.resize(members_.size());
  for (size_t i = 0; i < members_.size(); ++i) {
    const BoneMotion& m = frame_of_[members_[i]];
    if (!StartPoses(m, &start_[i])) return false;
    const size_t markers = bones_[members_[i]].markers.size();
    if (m.shape.size() < markers) return false;
    local_[i].assign(m.shape.begin(), m.shape.begin() + markers);
  }
  motion_.assign(frames, std::vector<double>(6 * members_.size(), 0.0));
  centre_.resize(joint_ids_.size());
  for (size_t i = 0; i < joint_ids_.size(); ++i) {
    const JointEstimate& j = joints_[joint_ids_[i]];
    int side = 0;
    for (int bone : {j.bone_a, j.bone_b}) {
      const int slot = Slot(bone);
      const BoneMotion& m = frame_of_[bone];
      const bool ok = slot >= 0 ? MeanInFrame(m, start_[slot], m.valid, j.world, &centre_[i][side])
                                : MeanInFrame(m, m.world_from_local, m.valid, j.world,
                                              &centre_[i][side]);
      if (!ok) return false;
      ++side;
    }
  }
  return true;
}

bool Section::Solve(ChainRefinementSummary* summary) {
  if (!Start()) return false;
  const int frames = s_.frame_count;
  const int k = static_cast<int>(members_.size());
  const int pose_size = 6 * k;
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::HuberLoss huber(o_.huber_m);
  // support[slot][f]: points that fix the member's pose in frame f (markers and joints).
  std::vector<std::vector<int>> support(k, std::vector<int>(frames, 0));
  std::vector<ceres::ResidualBlockId> data;
  for (int f = 0; f < frames; ++f) {
    double* pose = motion_[f].data();
    int blocks = 0;
    for (int i = 0; i < k; ++i) {
      const BoneMotion& own = bones_[members_[i]];
      for (size_t m = 0; m < own.markers.size(); ++m) {
        if (!s_.present(own.markers[m], f) || !IsPresent(local_[i][m])) continue;
        data.push_back(problem.AddResidualBlock(
            Dynamic<DynamicMarker, 3, 3>(
                new DynamicMarker(MarkerResidual(start_[i][f], s_.positions[own.markers[m]][f], i)),
                pose_size),
            &huber, pose, local_[i][m].data()));
        ++support[i][f];
        ++blocks;
      }
    }
    for (size_t q = 0; q < joint_ids_.size(); ++q) {
      const JointEstimate& j = joints_[joint_ids_[q]];
      const int sa = Slot(j.bone_a), sb = Slot(j.bone_b);
      if (sa >= 0 && sb >= 0) {
        data.push_back(problem.AddResidualBlock(
            Dynamic<DynamicInner, 3, 3, 3>(
                new DynamicInner(InnerJointResidual(start_[sa][f], start_[sb][f], sa, sb)),
                pose_size),
            &huber, pose, centre_[q][0].data(), centre_[q][1].data()));
        ++support[sa][f];
        ++support[sb][f];
      } else {
        const int slot = sa >= 0 ? sa : sb;
        const int fixed = sa >= 0 ? j.bone_b : j.bone_a;
        if (!frame_of_[fixed].valid[f]) continue;
        double* c_section = centre_[q][sa >= 0 ? 0 : 1].data();
        double* c_fixed = centre_[q][sa >= 0 ? 1 : 0].data();
        data.push_back(problem.AddResidualBlock(
            Dynamic<DynamicOuter, 3, 3, 3>(
                new DynamicOuter(OuterJointResidual(start_[slot][f],
                                                    frame_of_[fixed].world_from_local[f], slot)),
                pose_size),
            &huber, pose, c_section, c_fixed));
        ++support[slot][f];
      }
      ++blocks;
    }
    if (blocks > 0)
      problem.AddResidualBlock(PosePriorFor(k, o_.pose_prior), nullptr, pose);
  }
  if (data.empty()) return false;
  // The constants: held weakly where they start.
  const double w = o_.constant_prior * std::sqrt(static_cast<double>(frames));
  for (auto& member : local_)
    for (auto& p : member)
      if (problem.HasParameterBlock(p.data()))
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointPrior, 3, 3>(
                                     new PointPrior(p, w)),
                                 nullptr, p.data());
  for (auto& c : centre_)
    for (auto& p : c)
      if (problem.HasParameterBlock(p.data()))
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointPrior, 3, 3>(
                                     new PointPrior(p, w)),
                                 nullptr, p.data());
  // The joint that attaches the section to its parent was solved against the markers alone (a
  // sphere fit about a bone with a frame of its own): its centre in the parent is kept, since
  // the section's poses are freer than the parent's and would trade it for their own fit.
  for (size_t q = 0; q < joint_ids_.size(); ++q) {
    const JointEstimate& j = joints_[joint_ids_[q]];
    if (Slot(j.bone_a) < 0 && problem.HasParameterBlock(centre_[q][0].data()))
      problem.SetParameterBlockConstant(centre_[q][0].data());
  }
  auto rms = [&]() {
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = data;
    eo.apply_loss_function = false;
    std::vector<double> residuals;
    problem.Evaluate(eo, nullptr, &residuals, nullptr, nullptr);
    double sq = 0;
    for (double r : residuals) sq += r * r;
    return residuals.empty() ? 0.0 : std::sqrt(3 * sq / residuals.size());
  };
  const double before = rms();
  ceres::Solver::Options so;
  so.max_num_iterations = o_.max_iterations;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (auto& m : motion_)
    if (problem.HasParameterBlock(m.data())) ordering->AddElementToGroup(m.data(), 0);
  for (auto& member : local_)
    for (auto& p : member)
      if (problem.HasParameterBlock(p.data())) ordering->AddElementToGroup(p.data(), 1);
  for (auto& c : centre_)
    for (auto& p : c)
      if (problem.HasParameterBlock(p.data())) ordering->AddElementToGroup(p.data(), 1);
  so.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary result;
  ceres::Solve(so, &problem, &result);
  if (!result.IsSolutionUsable()) return false;
  const double after = rms();
  summary->rms_before_m += before;
  summary->rms_after_m += after;
  ++summary->sections;
  Write(support);
  return true;
}

void Section::Write(const std::vector<std::vector<int>>& support) {
  const int frames = s_.frame_count;
  for (size_t i = 0; i < members_.size(); ++i) {
    BoneMotion& m = frame_of_[members_[i]];
    for (int f = 0; f < frames; ++f) {
      const double* d = motion_[f].data() + 6 * i;
      const Eigen::Vector3d r(d[0], d[1], d[2]);
      Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
      if (r.norm() > 0) motion.linear() = Eigen::AngleAxisd(r.norm(), r.normalized()).matrix();
      motion.translation() = Eigen::Vector3d(d[3], d[4], d[5]);
      m.world_from_local[f] = start_[i][f] * motion;
      // Three points (markers or joints) give a pose.
      m.valid[f] = support[i][f] >= 3 ? 1 : 0;
    }
    for (size_t k = 0; k < local_[i].size(); ++k) m.shape[k] = local_[i][k];
  }
  for (size_t q = 0; q < joint_ids_.size(); ++q) {
    JointEstimate& j = joints_[joint_ids_[q]];
    j.centre_in_a = centre_[q][0];
    j.centre_in_b = centre_[q][1];
    const BoneMotion& a = frame_of_[j.bone_a];
    const BoneMotion& b = frame_of_[j.bone_b];
    // A side with a frame of its own is the better witness of the centre: its markers fix it.
    const bool only_a = Slot(j.bone_a) < 0, only_b = Slot(j.bone_b) < 0;
    for (int f = 0; f < frames; ++f) {
      const bool va = a.valid[f] && !(only_b && b.valid[f]);
      const bool vb = b.valid[f] && !(only_a && a.valid[f]);
      if (va && vb)
        j.world[f] = 0.5 * (a.world_from_local[f] * j.centre_in_a +
                            b.world_from_local[f] * j.centre_in_b);
      else if (va)
        j.world[f] = a.world_from_local[f] * j.centre_in_a;
      else if (vb)
        j.world[f] = b.world_from_local[f] * j.centre_in_b;
      else
        j.world[f] = MissingPoint();
    }
  }
}

}  // namespace

ChainRefinementSummary RefineChains(const LabelledSequence& sequence,
                                    const std::vector<BoneMotion>& bones,
                                    const ChainRefinementOptions& options,
                                    std::vector<BoneMotion>* frame_of,
                                    std::vector<JointEstimate>* joints) {
  ChainRefinementSummary summary;
  const int n = static_cast<int>(bones.size());
  // Bones solved here: two or more markers that give no frame, a frame from virtual markers.
  std::vector<char> section_bone(n, 0);
  for (int b = 0; b < n; ++b)
    section_bone[b] = !bones[b].rigid && bones[b].markers.size() >= 2 && (*frame_of)[b].rigid;
  auto has_frame = [&](int b) { return bones[b].rigid || section_bone[b]; };
  // Sections: bones joined through joints between two section bones (union-find).
  std::vector<int> root(n);
  std::iota(root.begin(), root.end(), 0);
  auto find = [&](int b) {
    while (root[b] != b) b = root[b] = root[root[b]];
    return b;
  };
  std::vector<int> eligible;
  for (size_t q = 0; q < joints->size(); ++q) {
    const JointEstimate& j = (*joints)[q];
    if (j.bone_a < 0 || j.bone_b < 0 || j.world.empty()) continue;
    if (!(section_bone[j.bone_a] || section_bone[j.bone_b])) continue;
    if (!has_frame(j.bone_a) || !has_frame(j.bone_b)) continue;
    eligible.push_back(static_cast<int>(q));
    if (section_bone[j.bone_a] && section_bone[j.bone_b]) root[find(j.bone_a)] = find(j.bone_b);
  }
  for (int r = 0; r < n; ++r) {
    if (!section_bone[r] || find(r) != r) continue;
    std::vector<int> members, ids;
    for (int b = 0; b < n; ++b)
      if (section_bone[b] && find(b) == r) members.push_back(b);
    if (static_cast<int>(members.size()) > std::min(options.max_bones, 4)) continue;
    for (int q : eligible) {
      const JointEstimate& j = (*joints)[q];
      if ((section_bone[j.bone_a] && find(j.bone_a) == r) ||
          (section_bone[j.bone_b] && find(j.bone_b) == r))
        ids.push_back(q);
    }
    if (ids.empty()) continue;
    Section section(sequence, bones, members, ids, options, frame_of, joints);
    section.Solve(&summary);
  }
  return summary;
}

}  // namespace mocap::calibrator
