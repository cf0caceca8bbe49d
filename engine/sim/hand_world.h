// One environment's Bullet world: the Shadow Hand as a fixed-base btMultiBody with
// position-controlled joint drives, and one free rigid object. Mutable state; the immutable
// descriptions are the HandModel (engine/assets/shadow_hand.h) and ObjectShape below.
//
// Drives. IsaacLab's implicit PD (PhysX) is  tau = K (q* - q) - D qdot, clamped to the effort
// limit. Bullet's multibody joint motor is a velocity constraint, so each substep we give it the
// velocity the implicit PD reaches when the link inertia is negligible (it is: 1e-6 kg m^2 against
// D dt ~ 1e-3):  v* = K (q* - q) / (K dt + D), with the impulse bounded by effort * dt. Under
// load the drive is stiffer than PhysX's spring until the effort limit (deviation, documented).
// The drive rows are Bullet's joint-motor rows, built by JointDrives (joint_drives.h) at half
// the cost of a physics step.
// Coupled distal joints (J1) get the middle joint's command plus a tendon term of IsaacLab's
// tendon stiffness 30 / damping 0.1 pulling J1 onto J2.
//
// Joint limits are enforced by the drives (targets are clamped to the limits, and a joint pushed
// past a limit is driven back with up to its effort): Bullet 3.24's btMultiBodyJointLimitConstraint
// made the solver diverge when a joint rests on its limit (most joints do at q = 0).
//
// Gravity acts on the object only (IsaacLab disables gravity on the hand).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/assets/shadow_hand.h"

namespace reorient {

/// The object's collision shape and inertia, derived once from a library object.
struct ObjectShape {
  /// kBox, kCylinder, kSphere, kHull (or kCapsule: half_extents (r, h/2, 0), along z).
  using Type = ShapeType;
  Type type = Type::kHull;
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  ///< box; cylinder: (r, h/2, r) along axis
  int cylinder_axis = 2;                                   ///< 0 x, 1 y, 2 z
  std::vector<Eigen::Vector3d> hull;                       ///< kHull vertices (object frame, m)
  double mass = 0.1;                                       ///< kg
};

/// Primitive where exact (Rubik's cube: box; tuna can, marker: cylinder), otherwise the convex
/// hull of its vertices reduced by Bullet's btShapeHull (at most 42 support points).
ObjectShape object_shape_for(const ObjectModel& object);

struct PhysicsParams {
  double dt = 1.0 / 120.0;     ///< s
  int solver_iterations = 20;  ///< Bullet sequential-impulse iterations (a chain needs ~20)
  double friction = 1.0;       ///< hand and object (Bullet multiplies the two)
  double gravity = 9.81;       ///< m/s^2, on the object
  double object_scale = 1.0;
  double object_mass_scale = 1.0;
  double collision_margin = 0.001;  ///< m
};

/// Accumulated wall time of the physics phases (seconds).
struct PhysicsTimers {
  double collision = 0;
  double solver = 0;  ///< everything in a step that is not collision detection
  long steps = 0;
};

/// The const queries below reuse buffers of the world (no allocation per step), so one
/// HandWorld must not be queried from two threads at once.
class HandWorld {
 public:
  /// `base` is the world pose of the hand's fixed forearm frame.
  HandWorld(const HandModel& model, const Eigen::Isometry3d& base, const ObjectShape& object,
            const PhysicsParams& params);
  ~HandWorld();
  HandWorld(const HandWorld&) = delete;
  HandWorld& operator=(const HandWorld&) = delete;

  const HandModel& model() const { return model_; }
  const Eigen::Isometry3d& base() const { return base_; }

  /// Teleport the hand (q, qd: dim 24) and the object; clears contact caches and forces.
  void set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::Vector3d& p,
                 const Eigen::Quaterniond& rot, const Eigen::Vector3d& v, const Eigen::Vector3d& w);
  /// Joint position targets (dim 24; coupled distal entries are ignored: they follow J2).
  void set_targets(const Eigen::VectorXd& targets);
  /// Multiply the drive gains of joint j (domain randomisation).
  void set_gain_scale(int joint, double stiffness_scale, double damping_scale);
  /// Change the friction of hand and object.
  void set_friction(double friction);
  /// Remove or restore the object from the world (tests of the hand alone).
  void set_object_enabled(bool enabled);

  /// One physics step of params.dt.
  void step();

  Eigen::VectorXd joint_positions() const;   ///< (24) rad
  Eigen::VectorXd joint_velocities() const;  ///< (24) rad/s
  /// The same into a caller's vector (resized to 24; no allocation when it already is).
  void joint_positions(Eigen::VectorXd* out) const;
  void joint_velocities(Eigen::VectorXd* out) const;
  Eigen::Vector3d object_position() const;
  Eigen::Quaterniond object_rotation() const;
  Eigen::Vector3d object_linear_velocity() const;
  Eigen::Vector3d object_angular_velocity() const;
  /// World pose of every link frame (24; at the joint, not the centre of mass).
  void link_poses(std::vector<Eigen::Isometry3d>* out) const;
  /// World linear velocity of each link frame origin and angular velocity (24 each).
  void link_velocities(std::vector<Eigen::Vector3d>* lin, std::vector<Eigen::Vector3d>* ang) const;
  /// Contact force (N) and torque about the link frame (N m) on each fingertip link (world axes),
  /// from the last step's contact impulses. out: 5 x 6 (force, torque).
  void fingertip_wrenches(std::vector<Eigen::Matrix<double, 6, 1>>* out) const;
  /// Number of contact points between the object and the hand in the last step.
  int object_contacts() const;
  /// Total contact force (N, world) on the object from the last step's contact impulses.
  Eigen::Vector3d object_contact_force() const;
  /// The object's mass (kg) as simulated (after randomisation).
  double object_mass() const;
  /// Number of contact points of the last step, self-contacts included.
  int total_contacts() const;

  const PhysicsTimers& timers() const { return timers_; }
  void reset_timers() { timers_ = PhysicsTimers(); }

 private:
  struct Bullet;
  const HandModel& model_;
  Eigen::Isometry3d base_;
  PhysicsParams params_;
  std::unique_ptr<Bullet> bt_;
  Eigen::VectorXd targets_;
  Eigen::VectorXd stiffness_, damping_;
  std::vector<bool> coupled_;  ///< per joint: a coupled distal joint (follows its J2)
  PhysicsTimers timers_;
  bool object_enabled_ = true;
};

}  // namespace reorient
