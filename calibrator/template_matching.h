// Step 5 of skeleton calibration: name the calibrated bones after the humanoid template
// (model::kHumanoidTemplate) and pick the root.
//
// The calibrated tree is matched to the template as a topological minor: every calibrated bone
// maps to a distinct template bone, every calibrated joint to a template path (bones without
// markers, e.g. no Spine markers, are skipped at a small cost), and the children of a bone go to
// distinct branches. A trunk bone may stand for a chain of template trunk bones (Hips, Spine,
// Chest): a motion that barely bends the spine leaves the pelvis and the chest one rigid body, and
// the thighs, the head and the upper arms then all hang from it (at a cost, so that a trunk in
// pieces keeps its pieces), and pays nothing for it where its markers reach from the head's joint
// down to the pelvis (an upper body whose pelvis and chest are one bone is the Hips, not a Chest).
// A leg is a chain of a thigh and a shin at least, and where it hangs from the bone that carries
// the arms or the head its joint lies far from theirs (a piece of the head is never a thigh).
// Among the structural matches a soft length term (joint-to-joint distance
// against the template's proportions times the actor's size, taken from the T-pose extent)
// separates arms from legs and neck from spine, and a trunk-order term tells the pelvis end of the
// trunk from the head end where the structure leaves both open (an upper body: pelvis - chest -
// head, both ends leaves): the arms hang from the chest about two thirds of the way from the
// pelvis's markers to the head's, in any pose and world. Left and right are symmetric in the
// template; they are told apart by handedness from the rest pose: up points from the Hips to the
// head end of the spine, forward along the feet (ankle to toe), and left = up x forward. A body
// without feet (an upper body) takes forward from its head instead: the head's markers' centroid
// lies forward of the head's joint (the neck is behind the face; 9-41 mm on the studio bodies and
// CMU takes), used only when the feet give no direction and above 5 mm, else the sides are kept as
// matched (a note says which). A body without a pelvis (rooted at its chest) takes up from the
// shoulders' midpoint to the head's joint and forward from the elbows bent at rest (they flex
// forward) or, with straight arms, from the head's markers forward of the plane of the shoulders
// and the head's joint. Nothing is assumed about the world's up axis or the actor's facing.
//
// A structure without a branching bone, or one that does not fit the template, keeps generic
// names (`bone_<n>`) with the most central bone as the root.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace mocap::calibrator {

struct TreeGeometry {
  // Undirected joints (bone a, bone b) and each joint's centre in the rest frame (world).
  std::vector<std::pair<int, int>> joints;
  std::vector<Eigen::Vector3d> joint_at_rest;
  // Per bone: the markers' positions in the rest frame (world), possibly empty.
  std::vector<std::vector<Eigen::Vector3d>> markers_at_rest;
  // Size of the actor (largest extent of the markers in the rest frame), metres.
  double size_m = 1.7;
};

struct TemplateMatch {
  bool matched = false;
  std::vector<std::string> names;  // per bone
  int root = 0;
  // The match's score (one per bone placed, less the costs of skipped, truncated and covered
  // template bones and of lengths off the template's proportions): higher is better; compares
  // matches of variants of one tree.
  double score = 0;
  // Template bones that no calibrated bone maps to.
  std::vector<std::string> missing;
  // Per bone: the template trunk bones it stands for besides its own name (a trunk calibrated as
  // one bone named Hips also covers Spine and Chest); empty for most bones and when unmatched.
  std::vector<std::vector<std::string>> covers;
  // Why the template did not match, or which side decision was uncertain.
  std::vector<std::string> notes;
};

// Names the bones of the tree (all bones must be connected by `geometry.joints`).
TemplateMatch MatchHumanoidTemplate(int bone_count, const TreeGeometry& geometry);

// The bone minimising the largest hop count to any other bone (ties: more markers).
int CentralBone(int bone_count, const TreeGeometry& geometry);

}  // namespace mocap::calibrator
