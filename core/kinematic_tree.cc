#include "core/kinematic_tree.h"

#include <deque>
#include <stdexcept>
#include <unordered_set>

namespace mocap {

KinematicTree::KinematicTree(std::vector<std::string> names, std::vector<int> parents)
    : names_(std::move(names)), parents_(std::move(parents)) {
  const int num_bones = static_cast<int>(names_.size());
  if (num_bones == 0) throw std::invalid_argument("KinematicTree: no bones");
  if (static_cast<int>(parents_.size()) != num_bones) {
    throw std::invalid_argument("KinematicTree: " + std::to_string(names_.size()) + " names but " +
                                std::to_string(parents_.size()) + " parents");
  }
  std::unordered_set<std::string> seen;
  for (const std::string& name : names_) {
    if (name.empty()) throw std::invalid_argument("KinematicTree: empty bone name");
    if (!seen.insert(name).second) {
      throw std::invalid_argument("KinematicTree: bone name '" + name + "' appears twice");
    }
  }
  children_.assign(num_bones, {});
  for (int bone = 0; bone < num_bones; ++bone) {
    const int parent = parents_[bone];
    if (parent == -1) {
      if (root_ != -1) {
        throw std::invalid_argument("KinematicTree: two roots, '" + names_[root_] + "' and '" +
                                    names_[bone] + "'");
      }
      root_ = bone;
    } else if (parent < 0 || parent >= num_bones || parent == bone) {
      throw std::invalid_argument("KinematicTree: bone '" + names_[bone] +
                                  "' has an invalid parent index " + std::to_string(parent));
    } else {
      children_[parent].push_back(bone);
    }
  }
  if (root_ == -1) throw std::invalid_argument("KinematicTree: no root (a bone with parent -1)");

  // Breadth-first order from the root; a bone not reached lies on a cycle.
  std::deque<int> queue = {root_};
  while (!queue.empty()) {
    const int bone = queue.front();
    queue.pop_front();
    order_.push_back(bone);
    for (int child : children_[bone]) queue.push_back(child);
  }
  if (static_cast<int>(order_.size()) != num_bones) {
    throw std::invalid_argument("KinematicTree: some bones are not connected to the root '" +
                                names_[root_] + "' (a cycle in the parent links)");
  }

  // All-pairs distances by a breadth-first search from every bone over the undirected tree.
  distances_.assign(static_cast<size_t>(num_bones) * num_bones, -1);
  for (int source = 0; source < num_bones; ++source) {
    int* row = &distances_[static_cast<size_t>(source) * num_bones];
    row[source] = 0;
    std::deque<int> frontier = {source};
    while (!frontier.empty()) {
      const int bone = frontier.front();
      frontier.pop_front();
      auto visit = [&](int next) {
        if (next >= 0 && row[next] < 0) {
          row[next] = row[bone] + 1;
          frontier.push_back(next);
        }
      };
      visit(parents_[bone]);
      for (int child : children_[bone]) visit(child);
    }
  }
}

std::optional<int> KinematicTree::Find(const std::string& name) const {
  for (int bone = 0; bone < NumBones(); ++bone) {
    if (names_[bone] == name) return bone;
  }
  return std::nullopt;
}

std::vector<int> KinematicTree::BonesWithin(int bone, int max_distance) const {
  std::vector<int> bones;
  for (int other = 0; other < NumBones(); ++other) {
    if (Distance(bone, other) <= max_distance) bones.push_back(other);
  }
  return bones;
}

std::vector<int> KinematicTree::Subtree(int bone) const {
  std::vector<int> bones;
  for (int other = 0; other < NumBones(); ++other) {
    for (int ancestor = other; ancestor >= 0; ancestor = Parent(ancestor)) {
      if (ancestor == bone) {
        bones.push_back(other);
        break;
      }
    }
  }
  return bones;
}

}  // namespace mocap
