#include "calibrator/template_matching.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <tuple>

#include "services/model/humanoid_template.h"

namespace mocap::calibrator {
namespace {

constexpr double kImpossible = -1e18;
// Costs of a match: a template bone skipped inside a chain (no markers on a spine, a shoulder),
// one left below a calibrated leaf (no hand markers), and the squared log ratio of a calibrated
// bone length to the template's proportion. Skipping costs less than truncating so that a head
// on the chest is Head (Neck skipped), not Neck.
constexpr double kSkipPenalty = 0.1;
constexpr double kLimbSkipPenalty = 0.6;
constexpr double kTruncatePenalty = 0.15;
constexpr double kLengthWeight = 3.0;
// A root below the template's Hips costs this per level: enough to root a full body at its pelvis
// when the structure allows both, less than truncating a limb, so that an upper body is rooted at
// its Chest and not at a forearm named Hips whose hand is then a thigh (at 0.4 per level it was).
constexpr double kRootDepthPenalty = 0.1;
// Cost of a calibrated bone standing for one more template trunk bone (a trunk calibrated as one
// bone: Hips standing for Spine and Chest too). More than skipping a bare bone, so that a trunk
// with a bone of its own for the chest keeps it.
constexpr double kCoverPenalty = 0.5;
// The trunk's order (TrunkOrderTerm): along the line from the centroid of the pelvis's markers to
// the head's, the arms' joints on the chest lie 0.56-0.71 of the way from the pelvis at rest
// (studio bodies 0.63-0.71, CMU 85_12 0.56-0.59, measured 2026-12-15): the head's markers are
// about 0.55 of the pelvis's distance beyond them. The ratio's squared log is weighed as a
// length's, so a chain read backwards (the arms a third of the way up, a ratio near 1.8) costs
// 2-6 per arm and one read the right way at most 0.4.
constexpr double kHeadToPelvisBeyondArms = 0.55;
constexpr double kTrunkOrderWeight = kLengthWeight;
// The trunk's reach (TrunkReachTerm): a one-bone trunk that carries the pelvis's markers has
// them far from the head's joint, and pays no cost for standing for Spine and Chest too. The
// farthest marker of the bone the head hangs from, as a fraction of the actor's size from the
// head's joint: a chest alone 0.11-0.19 (studio and pipeline bodies, CMU 85_12 0.18), a trunk
// down to the pelvis about 0.31 (the template's Hips-to-Neck path; CMU 01_01 0.33). From the
// first bound to the second the cover's cost is paid back in proportion, so that an upper body
// whose pelvis and chest are one bone is the Hips with the sides from the head, not a Chest
// without an axis.
constexpr double kChestReach = 0.20;
constexpr double kPelvisReach = 0.26;

Eigen::Vector3d Centroid(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  return points.empty() ? c : Eigen::Vector3d(c / points.size());
}

struct Template {
  int n = 0;
  std::vector<int> parent, depth;
  std::vector<std::vector<int>> children;
  std::vector<double> fraction;
  Template() {
    n = static_cast<int>(model::kHumanoidTemplate.size());
    parent.assign(n, -1);
    depth.assign(n, 0);
    children.resize(n);
    fraction.resize(n);
    for (int i = 0; i < n; ++i) {
      const auto& b = model::kHumanoidTemplate[i];
      fraction[i] = b.offset_fraction;
      if (!b.parent.empty()) {
        parent[i] = model::HumanoidTemplateIndex(b.parent);
        children[parent[i]].push_back(i);
        depth[i] = depth[parent[i]] + 1;
      }
    }
  }
  // Template nodes in the subtree of t (including t).
  void Subtree(int t, std::vector<int>* out) const {
    out->push_back(t);
    for (int c : children[t]) Subtree(c, out);
  }
  // Sum of offset fractions from ancestor a (exclusive) down to t (inclusive).
  double PathFraction(int a, int t) const {
    double s = 0;
    for (int x = t; x != a && x >= 0; x = parent[x]) s += fraction[x];
    return s;
  }
};

class Matcher {
 public:
  Matcher(int n, const TreeGeometry& g) : n_(n), g_(g), adjacency_(n) {
    for (size_t j = 0; j < g.joints.size(); ++j) {
      adjacency_[g.joints[j].first].push_back({g.joints[j].second, static_cast<int>(j)});
      adjacency_[g.joints[j].second].push_back({g.joints[j].first, static_cast<int>(j)});
    }
  }

  // Best score of mapping the subtree of u (entered from `from` through joint `via`) with u -> t.
  // A bone may also stand for a chain of trunk bones below t (a trunk the motion barely bent is
  // one rigid body): its children then take the branches of every bone of the chain.
  double Best(int u, int from, int via, int t) {
    const auto key = std::make_tuple(u, from, t);
    if (auto it = memo_.find(key); it != memo_.end()) return it->second.score;
    Entry entry;
    std::vector<std::pair<int, int>> kids;  // (child, joint)
    for (const auto& [v, j] : adjacency_[u])
      if (v != from) kids.push_back({v, j});
    if (kids.empty()) {
      std::vector<int> below;
      tpl_.Subtree(t, &below);
      entry.score = 1.0 - kTruncatePenalty * (below.size() - 1);
      memo_[key] = entry;
      return entry.score;
    }
    for (const std::vector<int>& chain : Chains(t)) {
      // The branches leaving the chain, each with the chain bone it leaves from.
      std::vector<std::pair<int, int>> branches;  // (anchor, branch root)
      for (size_t i = 0; i < chain.size(); ++i)
        for (int c : tpl_.children[chain[i]])
          if (i + 1 == chain.size() || c != chain[i + 1]) branches.push_back({chain[i], c});
      if (kids.size() > branches.size()) continue;
      const double cover = kCoverPenalty * static_cast<double>(chain.size() - 1);
      std::vector<int> assign;
      const double s = AssignChildren(u, from, t, via, chain, kids, branches, &assign) - cover;
      if (s > entry.score + 1e-12) {
        entry.score = s;
        entry.kids = kids;
        entry.assign = std::move(assign);
        entry.chain = chain;
      }
    }
    memo_[key] = entry;
    return entry.score;
  }

  void Collect(int u, int from, int t, std::vector<int>* mapping,
               std::vector<std::vector<int>>* covers) {
    (*mapping)[u] = t;
    const Entry& e = memo_.at(std::make_tuple(u, from, t));
    if (e.chain.size() > 1) (*covers)[u].assign(e.chain.begin() + 1, e.chain.end());
    for (size_t c = 0; c < e.kids.size(); ++c)
      Collect(e.kids[c].first, u, e.assign[c], mapping, covers);
  }

  const Template& tpl() const { return tpl_; }

 private:
  struct Entry {
    double score = kImpossible;
    std::vector<std::pair<int, int>> kids;
    std::vector<int> assign;
    // The template bones u stands for: t, then the trunk bones below it that it covers.
    std::vector<int> chain;
  };

  // The chains a bone mapped to t may stand for: t alone, then t with one, two, ... trunk bones
  // below it (Spine, Chest), never a limb: a limb joint that did not move is a limb not
  // calibrated, but a spine that did not bend is still a trunk.
  std::vector<std::vector<int>> Chains(int t) const {
    std::vector<std::vector<int>> chains{{t}};
    if (!IsTrunk(t)) return chains;
    for (;;) {
      int next = -1;
      for (int c : tpl_.children[chains.back().back()])
        if (IsTrunk(c) && model::kHumanoidTemplate[c].name != "Hips") next = c;
      if (next < 0) return chains;
      chains.push_back(chains.back());
      chains.back().push_back(next);
    }
  }
  static bool IsTrunk(int t) {
    const std::string_view name = model::kHumanoidTemplate[t].name;
    return name == "Hips" || name == "Spine" || name == "Chest";
  }

  // Best injective placement of the children of u (mapped to t) in `branches`; `assign`
  // receives the template bone of each child.
  double AssignChildren(int u, int from, int t, int via, const std::vector<int>& chain,
                        const std::vector<std::pair<int, int>>& kids,
                        const std::vector<std::pair<int, int>>& branches,
                        std::vector<int>* assign) {
    // value[c][b]: best score of child c placed in branch b, and where.
    std::vector<std::vector<double>> value(kids.size(), std::vector<double>(branches.size()));
    std::vector<std::vector<int>> where(kids.size(), std::vector<int>(branches.size(), -1));
    for (size_t c = 0; c < kids.size(); ++c)
      for (size_t b = 0; b < branches.size(); ++b) {
        std::vector<int> nodes;
        tpl_.Subtree(branches[b].second, &nodes);
        value[c][b] = kImpossible;
        for (int tt : nodes) {
          if (IsLeg(tt) && IsTrunk(branches[b].first) && !HasChild(kids[c].first, u)) continue;
          const double sub = Best(kids[c].first, u, kids[c].second, tt);
          if (sub <= kImpossible / 2) continue;
          const double v =
              sub - SkipCost(branches[b].first, tt) + LengthTerm(via, kids[c].second, t, tt);
          if (v > value[c][b]) {
            value[c][b] = v;
            where[c][b] = tt;
          }
        }
      }
    // Injective assignment of children to branches (at most 5 of each: brute force).
    std::vector<int> perm(branches.size());
    for (size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<int>(i);
    double best = kImpossible;
    std::vector<int> placed(kids.size());
    do {
      double s = 1.0;
      for (size_t c = 0; c < kids.size() && s > kImpossible / 2; ++c) {
        const double v = value[c][perm[c]];
        s = v <= kImpossible / 2 ? kImpossible : s + v;
        placed[c] = where[c][perm[c]];
      }
      if (s > kImpossible / 2 && !LegsBelowArms(kids, placed)) s = kImpossible;
      if (s > kImpossible / 2)
        s += TrunkOrderTerm(from, kids, placed) + TrunkReachTerm(u, chain, kids, placed);
      if (s > best + 1e-12) {
        best = s;
        assign->assign(kids.size(), -1);
        for (size_t c = 0; c < kids.size(); ++c) (*assign)[c] = where[c][perm[c]];
      }
    } while (std::next_permutation(perm.begin(), perm.end()));
    return best;
  }

  // The order of the trunk, pelvis end to head end: the arms hang from the chest at about two
  // thirds of the way from the pelvis to the head (the neck is short, the lumbar spine long),
  // whatever the world's up axis. A chest entered from the bone below it (`from`) with children
  // placed as the head (Neck or Head) and the arms (in a Shoulder branch): the arms' joints on
  // the chest, projected on the line from the centroid of `from`'s markers to the head's, against
  // that proportion, as the length term does. It tells the two ends of a trunk chain apart that
  // the structure leaves open (an upper body: pelvis - chest - head, both ends leaves).
  double TrunkOrderTerm(int from, const std::vector<std::pair<int, int>>& kids,
                        const std::vector<int>& placed) const {
    if (from < 0 || g_.markers_at_rest[from].empty()) return 0;
    int head = -1;
    for (size_t c = 0; c < kids.size(); ++c) {
      const std::string_view name = model::kHumanoidTemplate[placed[c]].name;
      if ((name == "Neck" || name == "Head") && !g_.markers_at_rest[kids[c].first].empty())
        head = kids[c].first;
    }
    if (head < 0) return 0;
    const Eigen::Vector3d below = Centroid(g_.markers_at_rest[from]);
    const Eigen::Vector3d axis = Centroid(g_.markers_at_rest[head]) - below;
    if (axis.squaredNorm() < 1e-6) return 0;
    double term = 0;
    for (size_t c = 0; c < kids.size(); ++c) {
      if (!IsArm(placed[c])) continue;
      const double f = (g_.joint_at_rest[kids[c].second] - below).dot(axis) / axis.squaredNorm();
      const double clamped = std::clamp(f, 0.05, 0.95);
      const double r = std::log((1 - clamped) / clamped / kHeadToPelvisBeyondArms);
      term -= kTrunkOrderWeight * r * r;
    }
    return term;
  }
  // A leg hangs from the trunk below the arms: where a leg and an arm or the head hang from one
  // trunk bone, the leg's joint lies at least kChestReach of the actor's size from each of theirs
  // (the hips are about 0.3 of the body's height from the neck and 0.25 from the shoulders, the
  // shoulders 0.1-0.15 from the neck), so that a second piece of the head is never an arm that
  // sends the real arms to the legs, and never a thigh itself.
  bool LegsBelowArms(const std::vector<std::pair<int, int>>& kids,
                     const std::vector<int>& placed) const {
    const double apart = kChestReach * g_.size_m;
    for (size_t c = 0; c < kids.size(); ++c) {
      if (!IsLeg(placed[c])) continue;
      for (size_t o = 0; o < kids.size(); ++o)
        if ((IsArm(placed[o]) || IsHead(placed[o])) &&
            (g_.joint_at_rest[kids[c].second] - g_.joint_at_rest[kids[o].second]).norm() < apart)
          return false;
    }
    return true;
  }

  // The cover's cost paid back where the trunk bone u, standing for Hips, Spine and Chest, reaches
  // from the head's joint down to the pelvis (kChestReach, kPelvisReach). Zero where no head
  // hangs from u, u has no markers or stands for one bone.
  double TrunkReachTerm(int u, const std::vector<int>& chain,
                        const std::vector<std::pair<int, int>>& kids,
                        const std::vector<int>& placed) const {
    if (chain.size() < 2 || model::kHumanoidTemplate[chain.front()].name != "Hips" ||
        g_.markers_at_rest[u].empty() || g_.size_m <= 0)
      return 0;
    int head = -1;
    for (size_t c = 0; c < kids.size(); ++c)
      if (IsHead(placed[c])) head = kids[c].second;
    if (head < 0) return 0;
    double reach = 0;
    for (const auto& m : g_.markers_at_rest[u])
      reach = std::max(reach, (m - g_.joint_at_rest[head]).norm());
    const double evidence =
        std::clamp((reach / g_.size_m - kChestReach) / (kPelvisReach - kChestReach), 0.0, 1.0);
    return evidence * kCoverPenalty * static_cast<double>(chain.size() - 1);
  }
  bool HasChild(int u, int from) const {
    for (const auto& [v, j] : adjacency_[u])
      if (v != from) return true;
    return false;
  }
  static bool IsHead(int t) {
    const std::string_view name = model::kHumanoidTemplate[t].name;
    return name == "Neck" || name == "Head";
  }
  static bool IsLeg(int t) {
    const std::string_view name = model::kHumanoidTemplate[t].name;
    return name.ends_with("UpperLeg") || name.ends_with("LowerLeg") || name.ends_with("Foot") ||
           name.ends_with("Toes");
  }
  static bool IsArm(int t) {
    const std::string_view name = model::kHumanoidTemplate[t].name;
    return name.ends_with("Shoulder") || name.ends_with("UpperArm") ||
           name.ends_with("LowerArm") || name.ends_with("Hand");
  }

  // Template bones strictly between t and its descendant tt, skipped. Marker sets leave the
  // short bones bare (spine, neck, clavicles, toes) and those are cheap to skip; a long limb bone
  // always carries markers, so skipping one (naming an upper arm "Shoulder") costs much more.
  double SkipCost(int t, int tt) const {
    double cost = 0;
    for (int x = tpl_.parent[tt]; x != t && x >= 0; x = tpl_.parent[x]) {
      const std::string_view name = model::kHumanoidTemplate[x].name;
      const bool bare = name == "Spine" || name == "Neck" || name.ends_with("Shoulder") ||
                        name.ends_with("Toes");
      cost += bare ? kSkipPenalty : kLimbSkipPenalty;
    }
    return cost;
  }

  // Calibrated length of the bone between joints `in` and `out` against the template path.
  double LengthTerm(int in, int out, int t_from, int t_to) const {
    if (in < 0) return 0;
    const double d = (g_.joint_at_rest[out] - g_.joint_at_rest[in]).norm();
    const double expected = tpl_.PathFraction(t_from, t_to) * g_.size_m;
    if (d <= 1e-4 || expected <= 1e-4) return -kLengthWeight;
    const double r = std::log(d / expected);
    return -kLengthWeight * r * r;
  }

  int n_;
  const TreeGeometry& g_;
  std::vector<std::vector<std::pair<int, int>>> adjacency_;
  Template tpl_;
  std::map<std::tuple<int, int, int>, Entry> memo_;
};


void SwapMirroredLimbs(const Eigen::Vector3d& left, const TreeGeometry& g,
                       std::vector<std::string>* names);

// A forward cue without feet: the head's markers' centroid lies forward of the head's joint on
// the trunk (the neck is behind the face), measured across `up` at rest. Measured against the
// feet's forward on bodies that have both (2026-12-15): studio gym bodies +9 to +14 mm of 9-14,
// CMU 85_12 +41 of 42, CMU 01_01 +24 of 48 and +33 of 40 mm (one of 01_01's candidate trees,
// whose Head lies 20 cm off its joint, -74 mm); markers placed around the head at random (not on
// a face and a back of the head) give no cue (-9 to +6 mm).
constexpr double kMinHeadForward = 0.005;

Eigen::Vector3d HeadForward(const TreeGeometry& g, const std::vector<std::string>& names,
                            const Eigen::Vector3d& up) {
  auto is = [&](int b, std::initializer_list<std::string_view> set) {
    return std::find(set.begin(), set.end(), names[b]) != set.end();
  };
  for (size_t j = 0; j < g.joints.size(); ++j) {
    const auto [a, b] = g.joints[j];
    for (const auto& [head, trunk] : {std::pair(a, b), std::pair(b, a)}) {
      if (!is(head, {"Head", "Neck"}) || !is(trunk, {"Neck", "Chest", "Spine", "Hips"})) continue;
      if (names[head] == "Neck" && std::find(names.begin(), names.end(), "Head") != names.end())
        continue;  // the Head's own joint is the cue, not the Neck's
      if (g.markers_at_rest[head].empty()) continue;
      Eigen::Vector3d h = Centroid(g.markers_at_rest[head]) - g.joint_at_rest[j];
      return h - h.dot(up) * up;
    }
  }
  return Eigen::Vector3d::Zero();
}

// The facing of a body without a pelvis (no Hips), from its shoulders and head: `left` from the
// right shoulder's joint on the trunk to the left's (as named), `up` from the shoulders'
// midpoint to the head's joint across it, and two cues of forward = left x up. The elbows: each
// forearm's deviation from its upper arm's line along forward (an elbow flexes forward, whatever
// the arm's pose; sin of the angle). The head: its markers' centroid forward of the plane through
// the shoulders and the head's joint (the face is forward of the neck), metres.
struct ShoulderFrame {
  bool valid = false;
  Eigen::Vector3d up = Eigen::Vector3d::Zero(), forward = Eigen::Vector3d::Zero();
  std::vector<double> elbow_flex;  // per arm with an elbow and a forearm tip
  double head_forward = 0;
};

ShoulderFrame FacingFromShoulders(const TreeGeometry& g, const std::vector<std::string>& names) {
  ShoulderFrame out;
  auto is_trunk = [&](int b) {
    return names[b] == "Hips" || names[b] == "Spine" || names[b] == "Chest";
  };
  auto joint_between = [&](int x, auto&& pred) {  // (joint, other bone) of x's joint to pred
    for (size_t j = 0; j < g.joints.size(); ++j) {
      const auto [a, b] = g.joints[j];
      const int other = a == x ? b : (b == x ? a : -1);
      if (other >= 0 && pred(other)) return std::pair(static_cast<int>(j), other);
    }
    return std::pair(-1, -1);
  };
  Eigen::Vector3d shoulder[2];
  int upper[2] = {-1, -1}, head = -1;
  Eigen::Vector3d head_joint = Eigen::Vector3d::Zero();
  for (int s = 0; s < 2; ++s) {
    const std::string side = s == 0 ? "Left" : "Right";
    for (size_t b = 0; b < names.size(); ++b)
      if (names[b] == side + "UpperArm") upper[s] = static_cast<int>(b);
    int first = -1;  // the arm's first bone, on the trunk
    for (size_t b = 0; b < names.size() && first < 0; ++b)
      if (names[b] == side + "Shoulder" || names[b] == side + "UpperArm") {
        const auto [j, trunk] = joint_between(static_cast<int>(b), is_trunk);
        if (j >= 0) {
          first = static_cast<int>(b);
          shoulder[s] = g.joint_at_rest[j];
        }
      }
    if (first < 0) return out;
  }
  for (size_t b = 0; b < names.size() && head < 0; ++b)
    if ((names[b] == "Head" || names[b] == "Neck") && !g.markers_at_rest[b].empty()) {
      const auto [j, trunk] = joint_between(static_cast<int>(b), is_trunk);
      if (j >= 0) {
        head = static_cast<int>(b);
        head_joint = g.joint_at_rest[j];
      }
    }
  if (head < 0) return out;
  const Eigen::Vector3d left = (shoulder[0] - shoulder[1]).normalized();
  Eigen::Vector3d up = head_joint - 0.5 * (shoulder[0] + shoulder[1]);
  up -= up.dot(left) * left;
  if (up.norm() < 0.02 || (shoulder[0] - shoulder[1]).norm() < 0.05) return out;
  out.valid = true;
  out.up = up.normalized();
  out.forward = left.cross(out.up);
  out.head_forward = (Centroid(g.markers_at_rest[head]) - head_joint).dot(out.forward);
  for (int s = 0; s < 2; ++s) {
    if (upper[s] < 0) continue;
    const auto [elbow, lower] =
        joint_between(upper[s], [&](int b) { return names[b].ends_with("LowerArm"); });
    if (elbow < 0) continue;
    const auto [wrist, hand] =
        joint_between(lower, [&](int b) { return names[b].ends_with("Hand"); });
    if (wrist < 0 && g.markers_at_rest[lower].empty()) continue;
    const Eigen::Vector3d tip =
        wrist >= 0 ? g.joint_at_rest[wrist] : Centroid(g.markers_at_rest[lower]);
    const Eigen::Vector3d u = (g.joint_at_rest[elbow] - shoulder[s]).normalized();
    const Eigen::Vector3d f = (tip - g.joint_at_rest[elbow]).normalized();
    out.elbow_flex.push_back((f - f.dot(u) * u).dot(out.forward));
  }
  return out;
}

// Cues that tell the facing without a pelvis (FacingFromShoulders), measured 2026-12-15 on
// bodies whose sides are known (the studio's and the pipeline's bodies, CMU 85_12 and 01_01),
// positive where they agree. The elbows at rest: the studio's and the pipeline's T-poses hold
// them straight (-5 to +2 degrees, no cue); CMU 85_12 bends them 60 and 54 degrees forward, 01_01
// 14 and 13; an arm counts when bent 10 degrees or more, and the arms that count must agree. The
// head: +2.3 to +6.8 mm on the studio bodies, +7.1 to +8.5 on the pipeline's (whose head markers
// lie at random), CMU 85_12 +21 and 01_01 +7 mm; used where no elbow is bent, from 2 mm.
constexpr double kMinElbowFlex = 0.17;  // sin(10 degrees)
constexpr double kMinHeadForwardOfShoulders = 0.002;

// The sides from the shoulders' frame (a body without a pelvis, or one whose feet and head across
// the Hips' up give nothing): the elbows first, else the head; each limb pair then checked
// against left = up x forward. Where neither cue holds the sides stay as matched, with a note.
void FixHandednessFromShoulders(const TreeGeometry& g, std::vector<std::string>* names,
                                std::vector<std::string>* notes) {
  const ShoulderFrame f = FacingFromShoulders(g, *names);
  if (!f.valid) {
    notes->push_back(
        "left/right: no two shoulders with a head between them to tell the facing direction; "
        "sides kept as matched");
    return;
  }
  int forward = 0, backward = 0;
  for (double flex : f.elbow_flex) {
    if (flex >= kMinElbowFlex) ++forward;
    if (flex <= -kMinElbowFlex) ++backward;
  }
  double sign = 0;
  if (forward + backward > 0 && (forward == 0 || backward == 0)) {
    sign = backward > 0 ? -1 : 1;
    notes->push_back("left/right: facing from the elbows, bent forward of the upper arms at rest");
  } else if (std::abs(f.head_forward) >= kMinHeadForwardOfShoulders) {
    sign = f.head_forward < 0 ? -1 : 1;
    const long mm = std::lround(std::abs(f.head_forward) * 1000);
    notes->push_back("left/right: facing from the head's markers, " + std::to_string(mm) +
                     " mm forward of the plane of the shoulders and the head's joint");
  } else {
    notes->push_back(
        "left/right: elbows straight and the head's markers over its joint: nothing tells the "
        "facing direction; sides kept as matched");
    return;
  }
  SwapMirroredLimbs(f.up.cross(sign * f.forward), g, names);
}

// Swaps Left/Right names where the geometry says the matcher picked the mirror image.
void FixHandedness(const TreeGeometry& g, std::vector<std::string>* names,
                   std::vector<std::string>* notes) {
  const int n = static_cast<int>(names->size());
  auto find = [&](const std::string& name) {
    for (int i = 0; i < n; ++i)
      if ((*names)[i] == name) return i;
    return -1;
  };
  auto centroid_of = [&](int b) { return Centroid(g.markers_at_rest[b]); };
  const int hips = find("Hips");
  int top = -1;
  for (const char* name : {"Head", "Neck", "Chest", "Spine"})
    if (top < 0) top = find(name);
  if (hips < 0 || top < 0) {
    FixHandednessFromShoulders(g, names, notes);
    return;
  }
  const Eigen::Vector3d up = (centroid_of(top) - centroid_of(hips)).normalized();
  // Forward: from each ankle to the foot marker farthest from it.
  Eigen::Vector3d forward = Eigen::Vector3d::Zero();
  for (const char* side : {"Left", "Right"}) {
    const int foot = find(std::string(side) + "Foot");
    if (foot < 0) continue;
    int ankle = -1;
    for (size_t j = 0; j < g.joints.size(); ++j) {
      const auto [a, b] = g.joints[j];
      const int other = a == foot ? b : (b == foot ? a : -1);
      if (other >= 0 && (*names)[other] == std::string(side) + "LowerLeg") ankle = static_cast<int>(j);
    }
    if (ankle < 0) continue;
    std::vector<Eigen::Vector3d> points = g.markers_at_rest[foot];
    const int toes = find(std::string(side) + "Toes");
    if (toes >= 0) points.insert(points.end(), g.markers_at_rest[toes].begin(), g.markers_at_rest[toes].end());
    double far = -1;
    Eigen::Vector3d tip = Eigen::Vector3d::Zero();
    for (const auto& p : points)
      if ((p - g.joint_at_rest[ankle]).norm() > far) {
        far = (p - g.joint_at_rest[ankle]).norm();
        tip = p;
      }
    if (far > 0) forward += tip - g.joint_at_rest[ankle];
  }
  forward -= forward.dot(up) * up;
  if (forward.norm() < 0.02) {
    // Never overrides the feet: only a body without them takes its facing from the head.
    forward = HeadForward(g, *names, up);
    if (forward.norm() < kMinHeadForward) {
      notes->push_back(
          "left/right: no feet and no head markers forward of the head's joint across the Hips' "
          "up; trying the shoulders");
      FixHandednessFromShoulders(g, names, notes);
      return;
    }
    notes->push_back("left/right: no feet; facing from the head's markers, " +
                     std::to_string(static_cast<int>(std::lround(forward.norm() * 1000))) +
                     " mm forward of the head's joint");
  }
  SwapMirroredLimbs(up.cross(forward.normalized()), g, names);
}

// The matcher places the arms and the legs independently, so each limb pair is checked on its
// own: the bone named Left must lie on the `left` side of its Right twin.
void SwapMirroredLimbs(const Eigen::Vector3d& left, const TreeGeometry& g,
                       std::vector<std::string>* names) {
  auto find = [&](const std::string& name) {
    for (size_t i = 0; i < names->size(); ++i)
      if ((*names)[i] == name) return static_cast<int>(i);
    return -1;
  };
  const std::vector<std::vector<std::string>> limbs = {
      {"Shoulder", "UpperArm", "LowerArm", "Hand"}, {"UpperLeg", "LowerLeg", "Foot", "Toes"}};
  for (const auto& limb : limbs) {
    // A limb without its twin (an amputee, a set without one arm) is compared with the trunk.
    std::vector<Eigen::Vector3d> trunk;
    for (const char* name : {"Hips", "Spine", "Chest"})
      if (const int b = find(name); b >= 0)
        trunk.insert(trunk.end(), g.markers_at_rest[b].begin(), g.markers_at_rest[b].end());
    double side = 0;
    for (const auto& part : limb) {
      const int l = find("Left" + part), r = find("Right" + part);
      const bool hl = l >= 0 && !g.markers_at_rest[l].empty();
      const bool hr = r >= 0 && !g.markers_at_rest[r].empty();
      if (hl && hr)
        side += (Centroid(g.markers_at_rest[l]) - Centroid(g.markers_at_rest[r])).dot(left);
      else if ((hl || hr) && !trunk.empty())
        side += (hl ? 1 : -1) *
                (Centroid(g.markers_at_rest[hl ? l : r]) - Centroid(trunk)).dot(left);
    }
    if (side >= 0) continue;
    for (auto& name : *names)
      for (const auto& part : limb) {
        if (name == "Left" + part) name = "Right" + part;
        else if (name == "Right" + part) name = "Left" + part;
      }
  }
}

}  // namespace

int CentralBone(int n, const TreeGeometry& g) {
  std::vector<std::vector<int>> adjacency(n);
  for (const auto& [a, b] : g.joints) {
    adjacency[a].push_back(b);
    adjacency[b].push_back(a);
  }
  int best = 0, best_ecc = std::numeric_limits<int>::max();
  size_t best_markers = 0;
  for (int s = 0; s < n; ++s) {
    std::vector<int> dist(n, -1);
    std::vector<int> queue{s};
    dist[s] = 0;
    int ecc = 0;
    for (size_t q = 0; q < queue.size(); ++q)
      for (int v : adjacency[queue[q]])
        if (dist[v] < 0) {
          dist[v] = dist[queue[q]] + 1;
          ecc = std::max(ecc, dist[v]);
          queue.push_back(v);
        }
    const size_t markers = g.markers_at_rest[s].size();
    if (ecc < best_ecc || (ecc == best_ecc && markers > best_markers)) {
      best = s;
      best_ecc = ecc;
      best_markers = markers;
    }
  }
  return best;
}

TemplateMatch MatchHumanoidTemplate(int n, const TreeGeometry& g) {
  TemplateMatch out;
  auto generic = [&](const std::string& why) {
    out.matched = false;
    out.names.clear();
    for (int i = 0; i < n; ++i) out.names.push_back("bone_" + std::to_string(i));
    out.covers.assign(n, {});
    out.root = CentralBone(n, g);
    out.notes.push_back(why);
    return out;
  };
  std::vector<int> degree(n, 0);
  for (const auto& [a, b] : g.joints) {
    ++degree[a];
    ++degree[b];
  }
  if (n < 4 || *std::max_element(degree.begin(), degree.end()) < 3)
    return generic("no branching bone: the structure is too ambiguous to name");
  Matcher matcher(n, g);
  double best = kImpossible;
  int best_root = -1, best_t = -1;
  for (int u = 0; u < n; ++u)
    for (int t = 0; t < matcher.tpl().n; ++t) {
      const double s = matcher.Best(u, -1, -1, t) - kRootDepthPenalty * matcher.tpl().depth[t];
      if (s > best) {
        best = s;
        best_root = u;
        best_t = t;
      }
    }
  if (best_root < 0) return generic("the structure does not fit the humanoid template");
  std::vector<int> mapping(n, -1);
  std::vector<std::vector<int>> covers(n);
  matcher.Collect(best_root, -1, best_t, &mapping, &covers);
  out.matched = true;
  out.root = best_root;
  out.score = best;
  out.covers.resize(n);
  std::vector<char> used(model::kHumanoidTemplate.size(), 0);
  for (int i = 0; i < n; ++i) {
    out.names.push_back(std::string(model::kHumanoidTemplate[mapping[i]].name));
    used[mapping[i]] = 1;
    for (int t : covers[i]) {
      out.covers[i].push_back(std::string(model::kHumanoidTemplate[t].name));
      used[t] = 1;
    }
  }
  for (size_t t = 0; t < used.size(); ++t)
    if (!used[t]) out.missing.push_back(std::string(model::kHumanoidTemplate[t].name));
  FixHandedness(g, &out.names, &out.notes);
  return out;
}

}  // namespace mocap::calibrator
