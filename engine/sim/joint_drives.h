// Velocity drives for every joint of a fixed-base btMultiBody of revolute joints, as one
// multibody constraint with one solver row per joint (internal to engine/sim: Bullet types).
//
// Why not Bullet's btMultiBodyJointMotor (one constraint per joint): each motor is a
// constraint between the body and itself, so every row carries a second, all-zero Jacobian
// that the solver still processes, and each row's response to a unit impulse (a column of
// M(q)^-1) costs one articulated-body pass over the whole tree. For the 24-joint hand that was
// 42 % of a physics step. Here the rows name the body once, and the 24 response columns come
// from one Cholesky factorisation of the joint-space inertia M(q) (joint_space_inertia below).
//
// The rows are the motors': target joint velocity v*, impulse bounded by +-max_impulse, no
// position term, rhs = (v* - qdot) / M^-1_jj, and in the order Bullet solves n motors in (see
// the constructor), so the hand moves as it did with them up to float rounding.
#pragma once

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <vector>

namespace reorient {

/// Joint-space inertia M(q) (n x n, n = number of joints) of a fixed-base multibody whose
/// joints are all revolute, from the body's cached kinematics (the configuration its
/// articulated-body pass uses). Throws std::invalid_argument for another kind of body.
/// `scratch` (optional) holds the per-link buffers between calls, so that a caller computing
/// M every physics step (JointDrives) does not allocate.
struct InertiaScratch {
  std::vector<Eigen::Quaterniond> rot;
  std::vector<Eigen::Vector3d> com, axis, pivot, lin, ang_inertia;
  std::vector<int> chain;
};
void joint_space_inertia(const btMultiBody& body, Eigen::MatrixXd* out,
                         InertiaScratch* scratch = nullptr);

class JointDrives : public btMultiBodyConstraint {
 public:
  /// `max_impulse[j]`: the bound on joint j's impulse per step (effort * dt), > 0.
  JointDrives(btMultiBody* body, const std::vector<double>& max_impulse);

  void set_velocity_target(int joint, double velocity) { target_[joint] = btScalar(velocity); }
  double velocity_target(int joint) const { return target_[joint]; }

  void finalizeMultiDof() override;
  int getIslandIdA() const override;
  int getIslandIdB() const override { return -1; }
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;
  void debugDraw(btIDebugDraw*) override {}

 private:
  std::vector<btScalar> target_, max_impulse_;
  std::vector<int> row_order_;  ///< joint of each solver row
  Eigen::MatrixXd inertia_, inverse_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  InertiaScratch inertia_scratch_;
};

}  // namespace reorient
