#include "engine/sim/hand_world.h"

#include <btBulletDynamicsCommon.h>
#include <BulletCollision/CollisionShapes/btShapeHull.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <algorithm>
#include <stdexcept>

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/sim/joint_drives.h"

namespace reorient {
namespace {

btVector3 bt(const Eigen::Vector3d& v) { return btVector3(btScalar(v.x()), btScalar(v.y()), btScalar(v.z())); }
btQuaternion bt(const Eigen::Quaterniond& q) {
  return btQuaternion(btScalar(q.x()), btScalar(q.y()), btScalar(q.z()), btScalar(q.w()));
}
Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Quaterniond eig(const btQuaternion& q) { return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()); }

// Collision groups: one bit per hand chain, one for the object.
constexpr int kObjectGroup = 1 << 6;
constexpr int kAllGroups = (1 << 7) - 1;
int chain_bit(HandChain c) { return 1 << static_cast<int>(c); }
// The four fingers do not collide with each other (the issue's "fingers vs palm, thumb vs
// fingers"); each collides with the palm, the thumb and the object.
constexpr int kFingerBits = (1 << 1) | (1 << 2) | (1 << 3) | (1 << 4);
int collision_mask(const HandLink& l) {
  int mask = kAllGroups & ~chain_bit(l.chain);
  if (l.chain != HandChain::kPalm && l.chain != HandChain::kThumb) mask &= ~kFingerBits;
  if (!l.collides_with_palm) mask &= ~chain_bit(HandChain::kPalm);
  return mask;
}

// Tendon coupling J1 -> J2 (IsaacLab fixed tendon: limit stiffness 30, damping 0.1).
constexpr double kTendonStiffness = 30.0;
constexpr double kTendonDamping = 0.1;

// A dynamics world that times collision detection.
class TimedWorld : public btMultiBodyDynamicsWorld {
 public:
  TimedWorld(btDispatcher* d, btBroadphaseInterface* b, btMultiBodyConstraintSolver* s,
             btCollisionConfiguration* c, PhysicsTimers* timers)
      : btMultiBodyDynamicsWorld(d, b, s, c), timers_(timers) {}
  void performDiscreteCollisionDetection() override {
    const Stopwatch sw;
    btMultiBodyDynamicsWorld::performDiscreteCollisionDetection();
    timers_->collision += sw.seconds();
  }

 private:
  PhysicsTimers* timers_;
};

// A hand link's primitive in the object's terms (a cylinder's half extents are (r, r, h/2)
// along z), so that make_shape below builds both.
ObjectShape link_primitive(const HandShape& s) {
  ObjectShape p;
  p.type = s.type;
  p.half_extents =
      s.type == ShapeType::kCylinder ? Eigen::Vector3d(s.size[0], s.size[0], s.size[1]) : s.size;
  p.cylinder_axis = 2;
  return p;
}

// The Bullet shape of a primitive scaled by `scale`: the one switch over the shape kinds (hand
// links and the object). Capsules and spheres keep Bullet's margin, their radius; the others
// get `margin`, set after the geometry (a hull's local AABB is computed first, as before).
std::unique_ptr<btCollisionShape> make_shape(const ObjectShape& s, double scale, double margin) {
  const Eigen::Vector3d h = s.half_extents * scale;
  std::unique_ptr<btCollisionShape> out;
  switch (s.type) {
    case ShapeType::kBox: out = std::make_unique<btBoxShape>(bt(h)); break;
    case ShapeType::kCylinder:
      if (s.cylinder_axis == 0) out = std::make_unique<btCylinderShapeX>(bt(h));
      else if (s.cylinder_axis == 1) out = std::make_unique<btCylinderShape>(bt(h));
      else out = std::make_unique<btCylinderShapeZ>(bt(h));
      break;
    case ShapeType::kCapsule:
      return std::make_unique<btCapsuleShapeZ>(btScalar(h[0]), btScalar(2 * h[1]));
    case ShapeType::kSphere: return std::make_unique<btSphereShape>(btScalar(h.x()));
    case ShapeType::kHull: {
      auto hull = std::make_unique<btConvexHullShape>();
      for (const auto& v : s.hull) hull->addPoint(bt(v * scale), false);
      hull->recalcLocalAabb();
      out = std::move(hull);
      break;
    }
  }
  out->setMargin(btScalar(margin));
  return out;
}

// Impulse of one contact point (normal and both friction directions) on body 0, world axes.
Eigen::Vector3d contact_impulse(const btManifoldPoint& pt) {
  return eig(pt.m_normalWorldOnB * pt.m_appliedImpulse +
             pt.m_lateralFrictionDir1 * pt.m_appliedImpulseLateral1 +
             pt.m_lateralFrictionDir2 * pt.m_appliedImpulseLateral2);
}

}  // namespace

ObjectShape object_shape_for(const ObjectModel& object) {
  ObjectShape s;
  s.mass = object.mass_kg;
  const Eigen::Vector3d e = object.extents.cast<double>();
  if (object.name == "rubiks_cube") {
    s.type = ObjectShape::Type::kBox;
    s.half_extents = e / 2;
  } else if (object.name == "tuna_can") {
    s.type = ObjectShape::Type::kCylinder;
    s.cylinder_axis = 2;
    const double r = (e.x() + e.y()) / 4;
    s.half_extents = {r, r, e.z() / 2};
  } else if (object.name == "large_marker") {
    s.type = ObjectShape::Type::kCylinder;
    s.cylinder_axis = 1;
    const double r = (e.x() + e.z()) / 4;
    s.half_extents = {r, e.y() / 2, r};
  } else {
    if (object.mesh.vertices.size() < 4)
      throw std::invalid_argument("object \"" + object.name + "\" has fewer than 4 vertices");
    btConvexHullShape all;
    for (const auto& v : object.mesh.vertices) all.addPoint(btVector3(v.x(), v.y(), v.z()), false);
    all.recalcLocalAabb();
    all.setMargin(0);
    btShapeHull hull(&all);
    hull.buildHull(0);
    s.type = ObjectShape::Type::kHull;
    for (int i = 0; i < hull.numVertices(); ++i) s.hull.push_back(eig(hull.getVertexPointer()[i]));
  }
  return s;
}

struct HandWorld::Bullet {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  std::unique_ptr<TimedWorld> world;
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::unique_ptr<JointDrives> drives;
  std::unique_ptr<btCollisionShape> object_shape;
  std::unique_ptr<btRigidBody> object;
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_v;
  // Buffers of the per-step queries (link velocities, fingertip wrenches), reused.
  std::vector<btVector3> scratch_omega, scratch_vel;
  std::vector<Eigen::Isometry3d> scratch_poses;

  ~Bullet() {
    if (!world) return;
    if (drives) world->removeMultiBodyConstraint(drives.get());
    for (auto& c : colliders) world->removeCollisionObject(c.get());
    if (object && object->getBroadphaseHandle()) world->removeRigidBody(object.get());
    world->removeMultiBody(body.get());
    world.reset();
  }
  void refresh_kinematics() {
    body->forwardKinematics(scratch_q, scratch_v);
    body->updateCollisionObjectWorldTransforms(scratch_q, scratch_v);
  }

  // The constructor's parts, in the order it calls them.
  void build_world(const PhysicsParams& params, PhysicsTimers* timers);
  void build_hand_body(const HandModel& model, const Eigen::Isometry3d& base);
  void build_link_colliders(const HandModel& model, const PhysicsParams& params);
  void build_drives(const HandModel& model, double dt);
  void build_object(const ObjectShape& object, const PhysicsParams& params);
};

void HandWorld::Bullet::build_world(const PhysicsParams& params, PhysicsTimers* timers) {
  world = std::make_unique<TimedWorld>(&dispatcher, &broadphase, &solver, &config, timers);
  world->setGravity(btVector3(0, 0, 0));  // the hand floats; the object gets its own gravity
  world->getSolverInfo().m_numIterations = params.solver_iterations;
}

// The multibody: base = forearm frame (fixed), each link frame at its centre of mass.
void HandWorld::Bullet::build_hand_body(const HandModel& model, const Eigen::Isometry3d& base) {
  const int n = model.num_joints();
  body = std::make_unique<btMultiBody>(n, btScalar(3.0), btVector3(0.0138f, 0.0138f, 0.00744f),
                                       /*fixedBase=*/true, /*canSleep=*/false);
  body->setBaseWorldTransform(btTransform(bt(Eigen::Quaterniond(base.rotation())),
                                          bt(Eigen::Vector3d(base.translation()))));
  for (int i = 0; i < n; ++i) {
    const HandLink& l = model.links[i];
    const Eigen::Vector3d parent_com =
        l.parent < 0 ? Eigen::Vector3d::Zero() : model.links[l.parent].com;
    body->setupRevolute(i, btScalar(l.mass), bt(l.inertia), l.parent, bt(l.rot.inverse()),
                        bt(l.axis), bt(l.pos - parent_com), bt(l.com),
                        /*disableParentCollision=*/true);
  }
  body->finalizeMultiDof();
  body->setLinearDamping(0);
  body->setAngularDamping(0);
  body->setHasSelfCollision(true);
  body->setUseGyroTerm(true);
  world->addMultiBody(body.get());
}

// One compound shape of primitives per link, centred at the link's centre of mass.
void HandWorld::Bullet::build_link_colliders(const HandModel& model, const PhysicsParams& params) {
  for (int i = 0; i < model.num_joints(); ++i) {
    const HandLink& l = model.links[i];
    auto compound = std::make_unique<btCompoundShape>();
    for (const HandShape& s : l.shapes) {
      shapes.push_back(make_shape(link_primitive(s), 1.0, params.collision_margin));
      compound->addChildShape(btTransform(bt(s.rot), bt(s.pos - l.com)), shapes.back().get());
    }
    auto col = std::make_unique<btMultiBodyLinkCollider>(body.get(), i);
    col->setCollisionShape(compound.get());
    col->setFriction(btScalar(params.friction));
    col->setRestitution(0);
    shapes.push_back(std::move(compound));
    world->addCollisionObject(col.get(), chain_bit(l.chain), collision_mask(l));
    body->getLink(i).m_collider = col.get();
    colliders.push_back(std::move(col));
  }
}

// The joint drives, their impulse bounded by effort * dt.
void HandWorld::Bullet::build_drives(const HandModel& model, double dt) {
  const int n = model.num_joints();
  std::vector<double> max_impulse(n);
  for (int i = 0; i < n; ++i) max_impulse[i] = model.links[i].effort * dt;
  drives = std::make_unique<JointDrives>(body.get(), max_impulse);
  world->addMultiBodyConstraint(drives.get());
}

// The free object, scaled and with its own gravity.
void HandWorld::Bullet::build_object(const ObjectShape& shape, const PhysicsParams& params) {
  object_shape = make_shape(shape, params.object_scale, params.collision_margin);
  const double mass = shape.mass * params.object_mass_scale;
  if (!(mass > 0)) throw std::invalid_argument("object mass must be > 0");
  btVector3 inertia;
  object_shape->calculateLocalInertia(btScalar(mass), inertia);
  btRigidBody::btRigidBodyConstructionInfo info(btScalar(mass), nullptr, object_shape.get(),
                                                inertia);
  info.m_friction = btScalar(params.friction);
  info.m_restitution = 0;
  object = std::make_unique<btRigidBody>(info);
  object->setActivationState(DISABLE_DEACTIVATION);
  world->addRigidBody(object.get(), kObjectGroup, kAllGroups);
  object->setGravity(btVector3(0, 0, btScalar(-params.gravity)));
}

HandWorld::HandWorld(const HandModel& model, const Eigen::Isometry3d& base,
                     const ObjectShape& object, const PhysicsParams& params)
    : model_(model), base_(base), params_(params), bt_(std::make_unique<Bullet>()) {
  const int n = model.num_joints();
  targets_ = Eigen::VectorXd::Zero(n);
  stiffness_.resize(n);
  damping_.resize(n);
  for (int j = 0; j < n; ++j) {
    stiffness_[j] = model.links[j].stiffness;
    damping_[j] = model.links[j].damping;
  }
  coupled_.assign(n, false);
  for (const auto& c : model.coupled) coupled_[c.first] = true;
  Bullet& b = *bt_;
  b.build_world(params, &timers_);
  b.build_hand_body(model, base);
  b.build_link_colliders(model, params);
  b.build_drives(model, params.dt);
  b.refresh_kinematics();
  b.build_object(object, params);
}

HandWorld::~HandWorld() = default;

void HandWorld::set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                          const Eigen::Vector3d& p, const Eigen::Quaterniond& rot,
                          const Eigen::Vector3d& v, const Eigen::Vector3d& w) {
  const int n = model_.num_joints();
  REORIENT_CHECK(q.size() == n && qd.size() == n, "set_state: q and qd need 24 entries");
  Bullet& b = *bt_;
  for (int i = 0; i < n; ++i) {
    b.body->setJointPos(i, btScalar(q[i]));
    b.body->setJointVel(i, btScalar(qd[i]));
  }
  b.body->clearForcesAndTorques();
  b.body->clearConstraintForces();
  b.refresh_kinematics();
  btTransform tr(bt(rot.normalized()), bt(p));
  b.object->setWorldTransform(tr);
  b.object->setInterpolationWorldTransform(tr);
  b.object->setLinearVelocity(bt(v));
  b.object->setAngularVelocity(bt(w));
  b.object->setInterpolationLinearVelocity(bt(v));
  b.object->setInterpolationAngularVelocity(bt(w));
  b.object->clearForces();
  // Forget contact caches so a reset state evolves the same whatever came before.
  auto* cache = b.world->getBroadphase()->getOverlappingPairCache();
  if (b.object->getBroadphaseHandle())
    cache->cleanProxyFromPairs(b.object->getBroadphaseHandle(), &b.dispatcher);
  for (auto& c : b.colliders) cache->cleanProxyFromPairs(c->getBroadphaseHandle(), &b.dispatcher);
  b.world->updateAabbs();
}

void HandWorld::set_targets(const Eigen::VectorXd& targets) {
  REORIENT_CHECK(targets.size() == model_.num_joints(), "set_targets: need 24 entries");
  targets_ = targets;
}

void HandWorld::set_gain_scale(int joint, double stiffness_scale, double damping_scale) {
  stiffness_[joint] = model_.links[joint].stiffness * stiffness_scale;
  damping_[joint] = model_.links[joint].damping * damping_scale;
}

void HandWorld::set_friction(double friction) {
  for (auto& c : bt_->colliders) c->setFriction(btScalar(friction));
  bt_->object->setFriction(btScalar(friction));
}

void HandWorld::set_object_enabled(bool enabled) {
  if (enabled == object_enabled_) return;
  if (enabled) {
    bt_->world->addRigidBody(bt_->object.get(), kObjectGroup, kAllGroups);
    bt_->object->setGravity(btVector3(0, 0, btScalar(-params_.gravity)));
  } else {
    bt_->world->removeRigidBody(bt_->object.get());
  }
  object_enabled_ = enabled;
}

void HandWorld::step() {
  const Stopwatch sw;
  const double collision0 = timers_.collision;
  Bullet& b = *bt_;
  const double dt = params_.dt;
  const int n = model_.num_joints();
  // Joint limits: a joint past a limit is driven back (half the violation per step).
  auto limited = [&](int j, double v) {
    const double q = b.body->getJointPos(j);
    const HandLink& l = model_.links[j];
    if (q < l.lower) v = std::max(v, 0.5 * (l.lower - q) / dt);
    if (q > l.upper) v = std::min(v, 0.5 * (l.upper - q) / dt);
    return v;
  };
  for (int j = 0; j < n; ++j) {
    if (coupled_[j]) continue;
    const double e = targets_[j] - b.body->getJointPos(j);
    const double v = stiffness_[j] * e / (stiffness_[j] * dt + damping_[j]);
    b.drives->set_velocity_target(j, limited(j, v));
  }
  for (const auto& [d, m] : model_.coupled) {
    const double qd = b.body->getJointPos(d), qm = b.body->getJointPos(m);
    const double v = stiffness_[m] * (targets_[m] - qd) / (stiffness_[m] * dt + damping_[m]) +
                     kTendonStiffness * (qm - qd) / (kTendonStiffness * dt + kTendonDamping);
    b.drives->set_velocity_target(d, limited(d, v));
  }
  b.world->stepSimulation(btScalar(dt), 0, btScalar(dt));
  timers_.solver += sw.seconds() - (timers_.collision - collision0);
  ++timers_.steps;
}

Eigen::VectorXd HandWorld::joint_positions() const {
  Eigen::VectorXd q;
  joint_positions(&q);
  return q;
}

Eigen::VectorXd HandWorld::joint_velocities() const {
  Eigen::VectorXd qd;
  joint_velocities(&qd);
  return qd;
}

void HandWorld::joint_positions(Eigen::VectorXd* out) const {
  out->resize(model_.num_joints());
  for (int i = 0; i < out->size(); ++i) (*out)[i] = bt_->body->getJointPos(i);
}

void HandWorld::joint_velocities(Eigen::VectorXd* out) const {
  out->resize(model_.num_joints());
  for (int i = 0; i < out->size(); ++i) (*out)[i] = bt_->body->getJointVel(i);
}

Eigen::Vector3d HandWorld::object_position() const {
  return eig(bt_->object->getWorldTransform().getOrigin());
}
Eigen::Quaterniond HandWorld::object_rotation() const {
  return eig(bt_->object->getWorldTransform().getRotation()).normalized();
}
Eigen::Vector3d HandWorld::object_linear_velocity() const {
  return eig(bt_->object->getLinearVelocity());
}
Eigen::Vector3d HandWorld::object_angular_velocity() const {
  return eig(bt_->object->getAngularVelocity());
}

void HandWorld::link_poses(std::vector<Eigen::Isometry3d>* out) const {
  const int n = model_.num_joints();
  out->resize(n);
  for (int i = 0; i < n; ++i) {
    const btTransform& t = bt_->colliders[i]->getWorldTransform();
    Eigen::Isometry3d com = Eigen::Isometry3d::Identity();
    com.translate(eig(t.getOrigin()));
    com.rotate(eig(t.getRotation()).normalized());
    (*out)[i] = com * Eigen::Translation3d(-model_.links[i].com);
  }
}

void HandWorld::link_velocities(std::vector<Eigen::Vector3d>* lin,
                                std::vector<Eigen::Vector3d>* ang) const {
  const int n = model_.num_joints();
  std::vector<btVector3>& omega = bt_->scratch_omega;
  std::vector<btVector3>& vel = bt_->scratch_vel;
  omega.resize(n + 1);
  vel.resize(n + 1);
  bt_->body->compTreeLinkVelocities(omega.data(), vel.data());
  lin->resize(n);
  ang->resize(n);
  for (int i = 0; i < n; ++i) {
    const btTransform& t = bt_->colliders[i]->getWorldTransform();
    const Eigen::Quaterniond r = eig(t.getRotation()).normalized();
    const Eigen::Vector3d w = r * eig(omega[i + 1]);
    const Eigen::Vector3d v_com = r * eig(vel[i + 1]);
    (*ang)[i] = w;
    (*lin)[i] = v_com + w.cross(-(r * model_.links[i].com));
  }
}

void HandWorld::fingertip_wrenches(std::vector<Eigen::Matrix<double, 6, 1>>* out) const {
  const auto& tips = model_.fingertips;
  out->assign(tips.size(), Eigen::Matrix<double, 6, 1>::Zero());
  std::vector<Eigen::Isometry3d>& poses = bt_->scratch_poses;
  link_poses(&poses);
  const double inv_dt = 1.0 / params_.dt;
  auto tip_slot = [&](const btCollisionObject* o) -> int {
    const auto* c = btMultiBodyLinkCollider::upcast(o);
    if (!c || c->m_multiBody != bt_->body.get()) return -1;
    for (std::size_t k = 0; k < tips.size(); ++k)
      if (tips[k] == c->m_link) return static_cast<int>(k);
    return -1;
  };
  btDispatcher* d = bt_->world->getDispatcher();
  for (int m = 0; m < d->getNumManifolds(); ++m) {
    const btPersistentManifold* man = d->getManifoldByIndexInternal(m);
    const int a = tip_slot(man->getBody0()), bslot = tip_slot(man->getBody1());
    if (a < 0 && bslot < 0) continue;
    for (int p = 0; p < man->getNumContacts(); ++p) {
      const btManifoldPoint& pt = man->getContactPoint(p);
      const Eigen::Vector3d f = contact_impulse(pt) * inv_dt;  // on body 0
      if (a >= 0) {
        const Eigen::Vector3d r = eig(pt.getPositionWorldOnA()) - poses[tips[a]].translation();
        (*out)[a].head<3>() += f;
        (*out)[a].tail<3>() += r.cross(f);
      }
      if (bslot >= 0) {
        const Eigen::Vector3d r = eig(pt.getPositionWorldOnB()) - poses[tips[bslot]].translation();
        (*out)[bslot].head<3>() -= f;
        (*out)[bslot].tail<3>() -= r.cross(f);
      }
    }
  }
}

int HandWorld::object_contacts() const {
  int count = 0;
  btDispatcher* d = bt_->world->getDispatcher();
  for (int m = 0; m < d->getNumManifolds(); ++m) {
    const btPersistentManifold* man = d->getManifoldByIndexInternal(m);
    if (man->getBody0() == bt_->object.get() || man->getBody1() == bt_->object.get())
      count += man->getNumContacts();
  }
  return count;
}

Eigen::Vector3d HandWorld::object_contact_force() const {
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  const btCollisionObject* obj = bt_->object.get();
  btDispatcher* d = bt_->world->getDispatcher();
  for (int m = 0; m < d->getNumManifolds(); ++m) {
    const btPersistentManifold* man = d->getManifoldByIndexInternal(m);
    const double sign = man->getBody0() == obj ? 1.0 : man->getBody1() == obj ? -1.0 : 0.0;
    if (sign == 0) continue;
    for (int p = 0; p < man->getNumContacts(); ++p) {
      const btManifoldPoint& pt = man->getContactPoint(p);
      f += sign * contact_impulse(pt);
    }
  }
  return f / params_.dt;
}

double HandWorld::object_mass() const {
  const btScalar inv = bt_->object->getInvMass();
  return inv > 0 ? 1.0 / inv : 0.0;
}

int HandWorld::total_contacts() const {
  int count = 0;
  btDispatcher* d = bt_->world->getDispatcher();
  for (int m = 0; m < d->getNumManifolds(); ++m)
    count += d->getManifoldByIndexInternal(m)->getNumContacts();
  return count;
}

}  // namespace reorient
