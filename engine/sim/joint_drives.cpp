#include "engine/sim/joint_drives.h"

#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <Eigen/Geometry>
#include <stdexcept>
#include <string>

namespace reorient {
namespace {

Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Quaterniond eig(const btQuaternion& q) {
  return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
}

void check_body(const btMultiBody& body) {
  if (!body.hasFixedBase()) throw std::invalid_argument("joint drives need a fixed-base multibody");
  for (int i = 0; i < body.getNumLinks(); ++i) {
    const btMultibodyLink& l = body.getLink(i);
    if (l.m_jointType != btMultibodyLink::eRevolute)
      throw std::invalid_argument("joint drives: link " + std::to_string(i) + " is not revolute");
    if (!(l.m_mass > 0) || !(l.m_inertiaLocal.x() > 0 && l.m_inertiaLocal.y() > 0 &&
                             l.m_inertiaLocal.z() > 0))
      throw std::invalid_argument("joint drives: link " + std::to_string(i) +
                                  " needs a positive mass and inertia");
  }
}

}  // namespace

void joint_space_inertia(const btMultiBody& body, Eigen::MatrixXd* out, InertiaScratch* scratch) {
  check_body(body);
  const int n = body.getNumLinks();
  InertiaScratch local;
  InertiaScratch& s = scratch ? *scratch : local;
  // Link frames in the world, built like Bullet's articulated-body pass from the cached
  // parent-to-link rotations and COM-to-COM vectors: rotation (link -> world), COM, joint axis
  // and a point on it.
  auto& rot = s.rot;
  auto& com = s.com;
  auto& axis = s.axis;
  auto& pivot = s.pivot;
  rot.resize(n + 1);
  com.resize(n + 1);
  axis.resize(n);
  pivot.resize(n);
  rot[0] = eig(body.getWorldToBaseRot()).conjugate();
  com[0] = eig(body.getBasePos());
  for (int i = 0; i < n; ++i) {
    const btMultibodyLink& l = body.getLink(i);
    const int parent = l.m_parent + 1;
    rot[i + 1] = rot[parent] * eig(body.getParentToLocalRot(i)).conjugate();
    com[i + 1] = com[parent] + rot[i + 1] * eig(body.getRVector(i));
    axis[i] = rot[i + 1] * eig(l.getAxisTop(0));
    pivot[i] = com[i + 1] - rot[i + 1] * eig(l.m_dVector);
  }
  // M = sum over links of  m J_v^T J_v + J_w^T I J_w,  the Jacobians at the link's COM; only
  // the link's ancestors have nonzero columns.
  out->setZero(n, n);
  auto& chain = s.chain;
  auto& lin = s.lin;
  auto& ang_inertia = s.ang_inertia;
  for (int i = 0; i < n; ++i) {
    const btMultibodyLink& l = body.getLink(i);
    const Eigen::Matrix3d r = rot[i + 1].toRotationMatrix();
    const Eigen::Matrix3d inertia = r * eig(l.m_inertiaLocal).asDiagonal() * r.transpose();
    chain.clear();
    lin.clear();
    ang_inertia.clear();
    for (int k = i; k >= 0; k = body.getLink(k).m_parent) {
      chain.push_back(k);
      lin.push_back(axis[k].cross(com[i + 1] - pivot[k]));
      ang_inertia.push_back(inertia * axis[k]);
    }
    for (std::size_t a = 0; a < chain.size(); ++a) {
      const int da = body.getLink(chain[a]).m_dofOffset;
      for (std::size_t b = a; b < chain.size(); ++b) {
        const int db = body.getLink(chain[b]).m_dofOffset;
        const double m = l.m_mass * lin[a].dot(lin[b]) + axis[chain[a]].dot(ang_inertia[b]);
        (*out)(da, db) += m;
        if (a != b) (*out)(db, da) += m;
      }
    }
  }
}

JointDrives::JointDrives(btMultiBody* body, const std::vector<double>& max_impulse)
    : btMultiBodyConstraint(body, nullptr, -1, -1, body->getNumLinks(), /*isUnilateral=*/false,
                            MULTIBODY_CONSTRAINT_1DOF_JOINT_MOTOR) {
  check_body(*body);
  const int n = body->getNumLinks();
  if (static_cast<int>(max_impulse.size()) != n)
    throw std::invalid_argument("joint drives: " + std::to_string(max_impulse.size()) +
                                " impulse bounds for " + std::to_string(n) + " joints");
  for (int j = 0; j < n; ++j) {
    if (!(max_impulse[j] > 0))
      throw std::invalid_argument("joint drives: the impulse bound of joint " + std::to_string(j) +
                                  " must be > 0");
    max_impulse_.push_back(btScalar(max_impulse[j]));
  }
  target_.assign(n, btScalar(0));
  // Row order. The sequential-impulse solver does not converge on these rows in its 20
  // iterations (light links, ill-conditioned M^-1): the result depends on the order of the
  // rows, and the hand's behaviour was validated with Bullet's per-joint motors. Bullet
  // solves those in the order its unstable quicksort by island leaves n equal keys in, so the
  // rows are emitted in that order, computed with the same sort.
  btAlignedObjectArray<int> order;
  for (int j = 0; j < n; ++j) order.push_back(j);
  order.quickSort([](int, int) { return false; });
  for (int i = 0; i < n; ++i) row_order_.push_back(order[i]);
  finalizeMultiDof();
}

void JointDrives::finalizeMultiDof() {
  allocateJacobiansMultiDof();
  m_numDofsFinalized = m_jacSizeBoth;
}

int JointDrives::getIslandIdA() const {
  if (const btMultiBodyLinkCollider* col = m_bodyA->getBaseCollider()) return col->getIslandTag();
  for (int i = 0; i < m_bodyA->getNumLinks(); ++i)
    if (const btMultiBodyLinkCollider* col = m_bodyA->getLink(i).m_collider)
      return col->getIslandTag();
  return -1;
}

void JointDrives::createConstraintRows(btMultiBodyConstraintArray& rows,
                                       btMultiBodyJacobianData& data,
                                       const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  btMultiBody* body = m_bodyA;
  const int n = body->getNumLinks();
  const int ndof = 6 + body->getNumDofs();

  // Every row's unit-impulse response is a column of M^-1 (the base does not move).
  joint_space_inertia(*body, &inertia_, &inertia_scratch_);
  llt_.compute(inertia_);
  if (llt_.info() != Eigen::Success)
    throw std::runtime_error(
        "joint drives: the hand's joint-space inertia is not positive definite");
  inverse_.setIdentity(n, n);
  llt_.solveInPlace(inverse_);

  int velocity_index = body->getCompanionId();
  if (velocity_index < 0) {
    velocity_index = data.m_deltaVelocities.size();
    body->setCompanionId(velocity_index);
    data.m_deltaVelocities.resize(velocity_index + ndof);
  }
  const int first = data.m_jacobians.size();
  data.m_jacobians.resize(first + n * ndof);  // new entries are zero
  data.m_deltaVelocitiesUnitImpulse.resize(first + n * ndof);
  const btScalar* velocity = body->getVelocityVector();
  const btVector3 zero(0, 0, 0);
  for (int r = 0; r < n; ++r) {
    const int j = row_order_[r];
    const int dof = body->getLink(j).m_dofOffset;
    const int at = first + r * ndof;
    btScalar* delta = &data.m_deltaVelocitiesUnitImpulse[at];
    data.m_jacobians[at + 6 + dof] = 1;
    for (int k = 0; k < n; ++k) delta[6 + k] = btScalar(inverse_(k, dof));

    btMultiBodySolverConstraint& row = rows.expandNonInitializing();
    row.m_multiBodyA = body;
    row.m_linkA = j;
    row.m_multiBodyB = nullptr;
    row.m_linkB = -1;
    row.m_solverBodyIdA = data.m_fixedBodyId;
    row.m_solverBodyIdB = data.m_fixedBodyId;
    row.m_deltaVelAindex = velocity_index;
    row.m_jacAindex = at;
    row.m_deltaVelBindex = -1;
    row.m_jacBindex = -1;
    row.m_relpos1CrossNormal = zero;
    row.m_contactNormal1 = zero;
    row.m_relpos2CrossNormal = zero;
    row.m_contactNormal2 = zero;
    row.m_angularComponentA = zero;
    row.m_angularComponentB = zero;
    row.m_appliedImpulse = 0;
    row.m_appliedPushImpulse = 0;
    row.m_friction = 0;
    const btScalar diagonal = delta[6 + dof];
    row.m_jacDiagABInv = diagonal > SIMD_EPSILON ? btScalar(1) / diagonal : btScalar(0);
    row.m_rhs = (target_[j] - velocity[6 + dof]) * row.m_jacDiagABInv;
    row.m_rhsPenetration = 0;
    row.m_cfm = 0;
    row.m_lowerLimit = -max_impulse_[j];
    row.m_upperLimit = max_impulse_[j];
    row.m_originalContactPoint = nullptr;
    row.m_overrideNumSolverIterations = info.m_numIterations;
    row.m_frictionIndex = -1;
    row.m_orgConstraint = this;
    row.m_orgDofIndex = j;
  }
}

}  // namespace reorient
