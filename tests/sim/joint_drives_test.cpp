#include "engine/sim/joint_drives.h"

#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <memory>

#include "engine/core/rng.h"
#include "tests/expect_error.h"

namespace reorient {
namespace {

// A branched tree like the hand's: a two-joint wrist, then three chains of three links.
constexpr int kLinks = 11;
int parent_of(int i) {
  if (i < 2) return i - 1;
  return (i - 2) % 3 == 0 ? 1 : i - 1;
}

btVector3 random_unit(Rng& rng) {
  btVector3 v(btScalar(rng.normal()), btScalar(rng.normal()), btScalar(rng.normal()));
  return v.normalized();
}

std::unique_ptr<btMultiBody> make_tree(std::uint64_t seed) {
  Rng rng(seed);
  auto body = std::make_unique<btMultiBody>(kLinks, btScalar(1), btVector3(1, 1, 1),
                                            /*fixedBase=*/true, /*canSleep=*/false);
  for (int i = 0; i < kLinks; ++i) {
    const btScalar mass = btScalar(rng.uniform(0.01, 0.3));
    const btVector3 inertia(btScalar(rng.uniform(1e-6, 1e-4)), btScalar(rng.uniform(1e-6, 1e-4)),
                            btScalar(rng.uniform(1e-6, 1e-4)));
    const btQuaternion rot(random_unit(rng), btScalar(rng.uniform(-1, 1)));
    const btVector3 offset(btScalar(rng.uniform(-0.02, 0.02)), btScalar(rng.uniform(-0.02, 0.02)),
                           btScalar(rng.uniform(0.02, 0.05)));
    const btVector3 com(btScalar(rng.uniform(-0.01, 0.01)), btScalar(rng.uniform(-0.01, 0.01)),
                        btScalar(rng.uniform(0.005, 0.02)));
    body->setupRevolute(i, mass, inertia, parent_of(i), rot, random_unit(rng), offset, com, true);
  }
  body->finalizeMultiDof();
  body->setBaseWorldTransform(btTransform(btQuaternion(btVector3(1, 2, 3).normalized(), 0.7),
                                          btVector3(0.1, -0.2, 0.3)));
  for (int i = 0; i < kLinks; ++i) body->setJointPos(i, btScalar(rng.uniform(-1.2, 1.2)));
  return body;
}

TEST(JointDrives, JointSpaceInertiaInvertsBulletsArticulatedResponse) {
  for (std::uint64_t seed : {1, 2, 3}) {
    auto body = make_tree(seed);
    btAlignedObjectArray<btScalar> r;
    btAlignedObjectArray<btVector3> v;
    btAlignedObjectArray<btMatrix3x3> m;
    body->computeAccelerationsArticulatedBodyAlgorithmMultiDof(
        btScalar(1.0 / 120), r, v, m, /*isConstraintPass=*/false,
        /*jointFeedbackInWorldSpace=*/false, /*jointFeedbackInJointFrame=*/false);
    Eigen::MatrixXd inertia;
    joint_space_inertia(*body, &inertia);
    ASSERT_EQ(inertia.rows(), kLinks);
    EXPECT_LT((inertia - inertia.transpose()).norm(), 1e-12);
    const Eigen::MatrixXd inverse = inertia.inverse();
    // Bullet's response to a unit impulse on joint j is column j of M^-1.
    for (int j = 0; j < kLinks; ++j) {
      std::vector<btScalar> impulse(6 + kLinks, 0), response(6 + kLinks, 0);
      impulse[6 + j] = 1;
      body->calcAccelerationDeltasMultiDof(impulse.data(), response.data(), r, v);
      for (int k = 0; k < 6; ++k) EXPECT_EQ(response[k], 0) << "the fixed base moved";
      double err = 0, scale = 0;
      for (int k = 0; k < kLinks; ++k) {
        err = std::max(err, std::abs(response[6 + k] - inverse(k, j)));
        scale = std::max(scale, std::abs(inverse(k, j)));
      }
      EXPECT_LT(err, 2e-4 * scale) << "seed " << seed << " joint " << j;
    }
  }
}

// One world per drive implementation, same tree, gravity on, no contacts.
struct World {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  btMultiBodyDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  std::unique_ptr<btMultiBody> body = make_tree(7);
  std::vector<std::unique_ptr<btMultiBodyJointMotor>> motors;
  std::unique_ptr<JointDrives> drives;
  // Bullet solves a multibody's constraints only in the island of its colliders.
  btSphereShape sphere{0.005f};
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;

  explicit World(bool bullet_motors, const std::vector<double>& max_impulse) {
    world.setGravity(btVector3(0, 0, -9.81f));
    world.getSolverInfo().m_numIterations = 20;
    world.addMultiBody(body.get());
    for (int i = 0; i < kLinks; ++i) {
      colliders.push_back(std::make_unique<btMultiBodyLinkCollider>(body.get(), i));
      colliders.back()->setCollisionShape(&sphere);
      world.addCollisionObject(colliders.back().get(), 1, 0);  // collides with nothing
      body->getLink(i).m_collider = colliders.back().get();
    }
    if (bullet_motors) {
      for (int j = 0; j < kLinks; ++j) {
        motors.push_back(std::make_unique<btMultiBodyJointMotor>(body.get(), j, btScalar(0),
                                                                 btScalar(max_impulse[j])));
        world.addMultiBodyConstraint(motors.back().get());
      }
    } else {
      drives = std::make_unique<JointDrives>(body.get(), max_impulse);
      world.addMultiBodyConstraint(drives.get());
    }
  }
  ~World() {
    for (auto& m : motors) world.removeMultiBodyConstraint(m.get());
    if (drives) world.removeMultiBodyConstraint(drives.get());
    for (auto& c : colliders) world.removeCollisionObject(c.get());
    world.removeMultiBody(body.get());
  }
  void set_target(int j, double v) {
    if (drives) drives->set_velocity_target(j, v);
    else motors[j]->setVelocityTarget(btScalar(v), 1);
  }
};

TEST(JointDrives, FollowTheSameTrajectoryAsBulletsJointMotors) {
  // Small bounds on three joints so that their impulse limit binds.
  std::vector<double> max_impulse(kLinks, 0.05);
  max_impulse[1] = max_impulse[4] = max_impulse[8] = 2e-4;
  World motors(true, max_impulse), drives(false, max_impulse);
  const double dt = 1.0 / 120;
  double max_q = 0, max_qd = 0, travelled = 0;
  for (int step = 0; step < 240; ++step) {
    for (int j = 0; j < kLinks; ++j) {
      const double v = 2.0 * std::sin(0.05 * step * (j + 1) + j);
      motors.set_target(j, v);
      drives.set_target(j, v);
    }
    motors.world.stepSimulation(btScalar(dt), 0, btScalar(dt));
    drives.world.stepSimulation(btScalar(dt), 0, btScalar(dt));
    for (int j = 0; j < kLinks; ++j) {
      max_q = std::max(max_q, double(std::abs(motors.body->getJointPos(j) -
                                              drives.body->getJointPos(j))));
      max_qd = std::max(max_qd, double(std::abs(motors.body->getJointVel(j) -
                                                drives.body->getJointVel(j))));
    }
    travelled += std::abs(drives.body->getJointVel(0)) * dt;
  }
  EXPECT_GT(travelled, 0.5) << "the drives did not move the joints";
  // Measured: 1.4e-5 rad and 1.8e-4 rad/s (float rounding of the response columns). Rows in
  // joint order instead of Bullet's give 0.018 rad: the solver's result depends on the order.
  EXPECT_LT(max_q, 1e-4) << "joint positions diverged from Bullet's motors (rad)";
  EXPECT_LT(max_qd, 2e-3) << "joint velocities diverged from Bullet's motors (rad/s)";
  // The weak joint's bound binds, and the applied impulse is written back per joint.
  EXPECT_FLOAT_EQ(std::abs(drives.drives->getAppliedImpulse(1)), 2e-4f);
  EXPECT_FLOAT_EQ(drives.drives->getAppliedImpulse(1), motors.motors[1]->getAppliedImpulse(0));
}

TEST(JointDrives, BadBodiesAndBoundsAreNamed) {
  auto body = make_tree(1);
  reorient::testing::expect_error([&] { JointDrives d(body.get(), std::vector<double>(3, 1.0)); },
                                  "3 impulse bounds");
  std::vector<double> bounds(kLinks, 1.0);
  bounds[5] = 0;
  reorient::testing::expect_error([&] { JointDrives d(body.get(), bounds); }, "joint 5");
  btMultiBody floating(2, 1, btVector3(1, 1, 1), /*fixedBase=*/false, false);
  floating.setupRevolute(0, 1, btVector3(1, 1, 1), -1, btQuaternion::getIdentity(),
                         btVector3(0, 0, 1), btVector3(0, 0, 0.1f), btVector3(0, 0, 0.1f), true);
  floating.setupRevolute(1, 1, btVector3(1, 1, 1), 0, btQuaternion::getIdentity(),
                         btVector3(0, 0, 1), btVector3(0, 0, 0.1f), btVector3(0, 0, 0.1f), true);
  floating.finalizeMultiDof();
  reorient::testing::expect_error([&] { JointDrives d(&floating, std::vector<double>(2, 1.0)); },
                                  "fixed-base");
  btMultiBody slider(1, 1, btVector3(1, 1, 1), /*fixedBase=*/true, false);
  slider.setupPrismatic(0, 1, btVector3(1, 1, 1), -1, btQuaternion::getIdentity(),
                        btVector3(0, 0, 1), btVector3(0, 0, 0.1f), btVector3(0, 0, 0.1f), true);
  slider.finalizeMultiDof();
  reorient::testing::expect_error([&] { JointDrives d(&slider, std::vector<double>(1, 1.0)); },
                                  "not revolute");
}

}  // namespace
}  // namespace reorient
