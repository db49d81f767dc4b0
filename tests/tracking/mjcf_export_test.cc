#include "tracking/mjcf_export.h"

#include <mujoco/mujoco.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/scratch_folder.h"
#include "tests/tracking/physics_test_body.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::DefaultBody;
using testing::DefaultModel;
using testing::DefaultRig;
using testing::RandomCoordinates;

struct ModelDeleter {
  void operator()(mjModel* model) const { mj_deleteModel(model); }
};
struct DataDeleter {
  void operator()(mjData* data) const { mj_deleteData(data); }
};

std::unique_ptr<mjModel, ModelDeleter> LoadMjcf(const std::string& xml, const MjcfOptions& options) {
  // Tagged: a test may hold a folder of its own meanwhile.
  const testing::ScratchFolder folder("load");
  const fs::path path = folder / (options.name + ".xml");
  WriteFileAtomically(path, xml);
  char error[1000] = "";
  std::unique_ptr<mjModel, ModelDeleter> model(mj_loadXML(path.c_str(), nullptr, error, sizeof(error)));
  EXPECT_NE(model, nullptr) << error;
  return model;
}

// Our coordinates, velocities and accelerations in MuJoCo's arrays, joint by joint (MuJoCo
// orders them depth-first in the file; ours by bone index).
void ToMujoco(const mjModel* m, const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& a,
              mjData* d) {
  const ArticulatedBody& body = DefaultBody();
  for (size_t bone = 0; bone < body.links.size(); ++bone) {
    const ArticulatedBody::Link& link = body.links[bone];
    if (link.parent >= 0 && link.offset < 0) continue;
    const int joint = mj_name2id(m, mjOBJ_JOINT, DefaultModel().Tree().Name(static_cast<int>(bone)).c_str());
    ASSERT_GE(joint, 0) << DefaultModel().Tree().Name(static_cast<int>(bone));
    mjtNum* qpos = d->qpos + m->jnt_qposadr[joint];
    const int dof = m->jnt_dofadr[joint];
    auto put_quaternion = [](const Eigen::Quaterniond& rotation, mjtNum* target) {
      target[0] = rotation.w(), target[1] = rotation.x(), target[2] = rotation.y(), target[3] = rotation.z();
    };
    if (link.parent < 0) {
      for (int k = 0; k < 3; ++k) qpos[k] = q[k];
      put_quaternion(AxisAngleToQuaternion(Eigen::Vector3d(q.segment<3>(3))) * link.parent_from_bone_rest.rotation, qpos + 3);
      for (int k = 0; k < 6; ++k) d->qvel[dof + k] = v[k], d->qacc[dof + k] = a[k];
    } else if (link.joint == JointType::kBall) {
      put_quaternion(AxisAngleToQuaternion(Eigen::Vector3d(q.segment<3>(link.offset))), qpos);
      for (int k = 0; k < 3; ++k) d->qvel[dof + k] = v[link.offset + k], d->qacc[dof + k] = a[link.offset + k];
    } else {
      qpos[0] = q[link.offset];
      d->qvel[dof] = v[link.offset], d->qacc[dof] = a[link.offset];
    }
  }
}

Eigen::VectorXd FromMujoco(const mjModel* m, const mjtNum* generalised) {
  const ArticulatedBody& body = DefaultBody();
  Eigen::VectorXd ours = Eigen::VectorXd::Constant(body.num_coordinates, std::nan(""));
  for (size_t bone = 0; bone < body.links.size(); ++bone) {
    const ArticulatedBody::Link& link = body.links[bone];
    if (link.parent >= 0 && link.offset < 0) continue;
    const int joint = mj_name2id(m, mjOBJ_JOINT, DefaultModel().Tree().Name(static_cast<int>(bone)).c_str());
    const int dof = m->jnt_dofadr[joint];
    const int offset = link.parent < 0 ? 0 : link.offset;
    const int count = link.parent < 0 ? 6 : (link.joint == JointType::kBall ? 3 : 1);
    for (int k = 0; k < count; ++k) ours[offset + k] = generalised[dof + k];
  }
  return ours;
}

TEST(MjcfExportTest, InverseDynamicsAgreesWithMujoco) {
  const ArticulatedBody& body = DefaultBody();
  const BodyShape shape = BodyShape::Mean(DefaultModel());
  std::mt19937 random(11);
  std::normal_distribution<double> normal(0, 1);
  double worst = 0;
  for (const Eigen::Vector3d& up : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.2, 0.9, -0.3).normalized()}) {
    MjcfOptions options;
    options.world_up = up;
    options.name = "cross_check";
    const std::string xml = MjcfDocument(DefaultModel(), shape, DefaultRig(), body, options);
    const std::unique_ptr<mjModel, ModelDeleter> m = LoadMjcf(xml, options);
    ASSERT_NE(m, nullptr);
    // Only the dynamics: no joint limits or contacts in mj_inverse's constraint forces.
    m->opt.disableflags |= mjDSBL_CONSTRAINT;
    ASSERT_EQ(m->nv, body.num_coordinates);
    const std::unique_ptr<mjData, DataDeleter> d(mj_makeData(m.get()));
    // The same masses.
    double mujoco_mass = 0;
    for (int b = 0; b < m->nbody; ++b) mujoco_mass += m->body_mass[b];
    EXPECT_NEAR(mujoco_mass, body.total_mass_kg, 1e-9 * body.total_mass_kg);

    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::VectorXd q = RandomCoordinates(&random, 0.8);
      Eigen::VectorXd v(q.size()), a(q.size());
      for (Eigen::Index i = 0; i < q.size(); ++i) v[i] = 2 * normal(random), a[i] = 10 * normal(random);
      ToMujoco(m.get(), q, v, a, d.get());
      mj_inverse(m.get(), d.get());
      const Eigen::VectorXd theirs = FromMujoco(m.get(), d->qfrc_inverse);
      Eigen::VectorXd ours(q.size());
      InverseDynamics<double>(body, q.data(), v.data(), a.data(), GravityAgainst(up), {}, ours.data());
      const double relative = (ours - theirs).cwiseAbs().maxCoeff() / theirs.cwiseAbs().maxCoeff();
      worst = std::max(worst, relative);
      EXPECT_LT(relative, 1e-6) << "trial " << trial << "\nours   " << ours.transpose() << "\ntheirs " << theirs.transpose();
    }
  }
  std::printf("RNEA vs mj_inverse, 40 random states: max |difference| / max |tau| = %.3g\n", worst);
}

TEST(MjcfExportTest, WrittenRestPoseStandsOnTheFloor) {
  const BodyShape shape = BodyShape::Mean(DefaultModel());
  MjcfOptions options;
  options.floor = true;
  options.name = "standing";
  const std::unique_ptr<mjModel, ModelDeleter> m =
      LoadMjcf(MjcfDocument(DefaultModel(), shape, DefaultRig(), DefaultBody(), options), options);
  ASSERT_NE(m, nullptr);
  const std::unique_ptr<mjData, DataDeleter> d(mj_makeData(m.get()));
  mj_forward(m.get(), d.get());
  // The head is about a body height above the floor, the root about half of it.
  const int head = mj_name2id(m.get(), mjOBJ_BODY, "Head"), hips = mj_name2id(m.get(), mjOBJ_BODY, "Hips");
  ASSERT_GE(head, 0);
  ASSERT_GE(hips, 0);
  EXPECT_GT(d->xpos[3 * head + 2], 1.3);
  EXPECT_LT(d->xpos[3 * head + 2], 2.0);
  EXPECT_GT(d->xpos[3 * hips + 2], 0.7);
  EXPECT_LT(d->xpos[3 * hips + 2], 1.2);
}

TEST(MjcfExportTest, ReadsSubjectShapeAndRejectsBadFiles) {
  const testing::ScratchFolder folder;
  const fs::path good = folder / "summary.json", bad = folder / "bad.json", empty = folder / "empty.json";
  WriteFileAtomically(good, R"({"fps": 30, "bone_lengths": {"LeftLeg": 0.5}, "frames_failed": []})");
  WriteFileAtomically(bad, R"({"bone_lengths": {"Tail": 0.5}})");
  WriteFileAtomically(empty, R"({"fps": 30})");
  const BodyShape shape = ReadSubjectShape(DefaultModel(), good);
  EXPECT_DOUBLE_EQ(shape.bone_lengths_m[*DefaultModel().Tree().Find("LeftLeg")], 0.5);
  try {
    ReadSubjectShape(DefaultModel(), bad);
    ADD_FAILURE() << "an unknown bone was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("Tail"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("bad.json"), std::string::npos) << error.what();
  }
  EXPECT_THROW(ReadSubjectShape(DefaultModel(), empty), InputError);
}

}  // namespace
}  // namespace mocap
