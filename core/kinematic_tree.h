// The topology of a skeleton: named bones, each with one parent (the root has none).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace mocap {

class KinematicTree {
 public:
  KinematicTree() = default;

  // Builds the tree from bone names and each bone's parent index (-1 for the root). Throws
  // std::invalid_argument unless there is exactly one root, names are unique and non-empty, and
  // every bone is reachable from the root (no cycles).
  KinematicTree(std::vector<std::string> names, std::vector<int> parents);

  int NumBones() const { return static_cast<int>(names_.size()); }
  const std::vector<std::string>& Names() const { return names_; }
  const std::string& Name(int bone) const { return names_[bone]; }
  // Parent of `bone`, -1 for the root.
  int Parent(int bone) const { return parents_[bone]; }
  const std::vector<int>& Parents() const { return parents_; }
  const std::vector<int>& Children(int bone) const { return children_[bone]; }
  int Root() const { return root_; }

  // Bones in breadth-first order from the root: every parent comes before its children.
  const std::vector<int>& TopologicalOrder() const { return order_; }

  // Index of the bone called `name`, or std::nullopt.
  std::optional<int> Find(const std::string& name) const;

  // Number of edges between two bones along the tree (0 for the same bone).
  int Distance(int bone_a, int bone_b) const { return distances_[bone_a * NumBones() + bone_b]; }

  // Bones within `max_distance` edges of `bone`, itself included, in increasing index order.
  std::vector<int> BonesWithin(int bone, int max_distance) const;

  // `bone` and every bone below it, in increasing index order.
  std::vector<int> Subtree(int bone) const;

 private:
  std::vector<std::string> names_;
  std::vector<int> parents_;
  std::vector<std::vector<int>> children_;
  std::vector<int> order_;
  std::vector<int> distances_;  // NumBones() x NumBones(), row-major
  int root_ = -1;
};

}  // namespace mocap
