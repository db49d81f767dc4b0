#include "core/kinematic_tree.h"

#include <gtest/gtest.h>

namespace mocap {
namespace {

// hips ─┬─ spine ── chest ─┬─ neck ── head
//       │                  └─ arm ── forearm
//       └─ thigh ── shin ── foot
KinematicTree MakeTree() {
  return KinematicTree({"hips", "spine", "chest", "neck", "head", "arm", "forearm", "thigh",
                        "shin", "foot"},
                       {-1, 0, 1, 2, 3, 2, 5, 0, 7, 8});
}

TEST(KinematicTreeTest, ParentsChildrenAndOrder) {
  const KinematicTree tree = MakeTree();
  EXPECT_EQ(tree.Root(), 0);
  EXPECT_EQ(tree.Children(2), (std::vector<int>{3, 5}));
  EXPECT_EQ(tree.Parent(9), 8);
  std::vector<int> position(tree.NumBones());
  for (size_t i = 0; i < tree.TopologicalOrder().size(); ++i) position[tree.TopologicalOrder()[i]] = i;
  for (int bone = 0; bone < tree.NumBones(); ++bone) {
    if (tree.Parent(bone) >= 0) {
      EXPECT_LT(position[tree.Parent(bone)], position[bone]);
    }
  }
  EXPECT_EQ(tree.Find("forearm"), 6);
  EXPECT_FALSE(tree.Find("tail").has_value());
}

TEST(KinematicTreeTest, BreadthFirstDistances) {
  const KinematicTree tree = MakeTree();
  EXPECT_EQ(tree.Distance(4, 4), 0);
  EXPECT_EQ(tree.Distance(4, 6), 4);   // head-neck-chest-arm-forearm
  EXPECT_EQ(tree.Distance(6, 4), 4);
  EXPECT_EQ(tree.Distance(9, 6), 7);   // foot to forearm through the hips
  EXPECT_EQ(tree.BonesWithin(2, 1), (std::vector<int>{1, 2, 3, 5}));
  EXPECT_EQ(tree.BonesWithin(0, 3).size(), 8u);  // all but head and forearm (4 edges away)
}

TEST(KinematicTreeTest, SubtreeIsTheBoneAndEverythingBelowIt) {
  const KinematicTree tree = MakeTree();
  EXPECT_EQ(tree.Subtree(2), (std::vector<int>{2, 3, 4, 5, 6}));
  EXPECT_EQ(tree.Subtree(6), (std::vector<int>{6}));
  EXPECT_EQ(tree.Subtree(7), (std::vector<int>{7, 8, 9}));
  EXPECT_EQ(tree.Subtree(0).size(), 10u);
}

TEST(KinematicTreeTest, RejectsMalformedTrees) {
  EXPECT_THROW(KinematicTree({}, {}), std::invalid_argument);
  EXPECT_THROW(KinematicTree({"a", "b"}, {-1, -1}), std::invalid_argument);  // two roots
  EXPECT_THROW(KinematicTree({"a", "b", "c"}, {-1, 2, 1}), std::invalid_argument);  // cycle
  EXPECT_THROW(KinematicTree({"a", "a"}, {-1, 0}), std::invalid_argument);  // duplicate name
  EXPECT_THROW(KinematicTree({"a", "b"}, {-1, 5}), std::invalid_argument);  // bad parent
  EXPECT_THROW(KinematicTree({"a", "b"}, {1, 0}), std::invalid_argument);   // no root
}

}  // namespace
}  // namespace mocap
