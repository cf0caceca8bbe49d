// The Shadow Dexterous Hand (E3M5, right hand) built in code from its published kinematics:
// link tree, joint axes and limits, segment lengths, masses, inertias and collision primitives
// (numbers: IsaacLab's Shadow Hand asset; the MuJoCo Menagerie model is the cross-check). Independent of any physics engine: the simulator (engine/sim) turns it into a
// Bullet multibody and the renderer draws the same primitives.
//
// Frames. Every link frame sits at its joint; at q = 0 it is placed at `pos`/`rot` in the frame
// of its parent (the fixed forearm base for parent -1). The palm's +z points along the fingers,
// its -y out of the palm (the palm normal). Quaternions are (w, x, y, z) (engine/geometry/so3.h).
//
// Joint order (24, depth first): WRJ2 WRJ1 | FFJ4 FFJ3 FFJ2 FFJ1 | MFJ4..MFJ1 | RFJ4..RFJ1 |
// LFJ5 LFJ4 LFJ3 LFJ2 LFJ1 | THJ5 THJ4 THJ3 THJ2 THJ1. Names follow Shadow's official convention;
// IsaacLab's `robot0_*` names are these minus one (robot0_FFJ1 = FFJ2, robot0_WRJ0 = WRJ1).
// The four fingers' distal joint J1 is tendon-coupled to the middle joint J2 (both follow the J2
// command), so 20 joints are actuated.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "engine/geometry/mesh.h"

namespace reorient {

/// A collision (and drawing) primitive in its link frame.
/// Kinds of collision primitive, shared by the hand's link shapes and the simulated object's
/// shape (ObjectShape, engine/sim/hand_world.h), so that one switch builds either in Bullet.
/// kHull (a convex hull of points) is for objects only.
enum class ShapeType { kBox, kCapsule, kSphere, kCylinder, kHull };

struct HandShape {
  using Type = ShapeType;  ///< kBox, kCapsule, kSphere or kCylinder
  Type type = Type::kSphere;
  /// kBox: half extents; kCapsule/kCylinder: (radius, half length along the shape's z, 0);
  /// kSphere: (radius, 0, 0). Metres.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();            ///< in the link frame (m)
  Eigen::Quaterniond rot = Eigen::Quaterniond::Identity();  ///< in the link frame
};

/// Which kinematic chain a link belongs to (self-collision groups).
enum class HandChain { kPalm = 0, kFirst, kMiddle, kRing, kLittle, kThumb };

struct HandLink {
  std::string name;     ///< "ffdistal"
  int parent = -1;      ///< index into HandModel::links; -1 = the fixed forearm base
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();            ///< joint origin in parent (m)
  Eigen::Quaterniond rot = Eigen::Quaterniond::Identity();  ///< link frame in parent at q = 0
  std::string joint;    ///< "FFJ1"
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit joint axis in the link frame
  double lower = 0, upper = 0;                      ///< joint limits (rad)
  double mass = 0;                                  ///< kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();    ///< centre of mass in the link frame (m)
  /// Principal moments (kg m^2) expressed along the link axes (the Menagerie's principal-frame
  /// rotations are 90-degree permutations except on two tiny links; see shadow_hand.cpp).
  Eigen::Vector3d inertia = Eigen::Vector3d::Zero();
  std::vector<HandShape> shapes;
  HandChain chain = HandChain::kPalm;
  /// False for links whose contact with the palm is excluded (knuckles, metacarpal, proximals,
  /// thumb base): they sit within millimetres of the palm boxes at rest.
  bool collides_with_palm = true;
  // Actuator (IsaacLab ImplicitActuator, shadow_hand.py).
  double stiffness = 1.0;  ///< N m / rad
  double damping = 0.1;    ///< N m s / rad
  double effort = 0.9;     ///< N m
};

struct HandModel {
  std::vector<HandLink> links;   ///< 24 links, one joint each, in joint order
  std::vector<int> actuated;     ///< 20 joint indices, in action order
  /// (distal, middle) joint pairs: the distal joint follows the middle joint's command.
  std::vector<std::pair<int, int>> coupled;
  std::vector<int> fingertips;   ///< ff, mf, rf, lf, th distal link indices
  int palm = -1;                 ///< index of the palm link
  /// Fingertip point in each distal link's frame (m): 26 mm (fingers), 27.5 mm (thumb) along z.
  std::vector<Eigen::Vector3d> tip_offsets;

  int num_joints() const { return static_cast<int>(links.size()); }
  int num_actuated() const { return static_cast<int>(actuated.size()); }
  /// Joint index by name ("FFJ3"); throws std::invalid_argument listing the names.
  int joint_index(const std::string& joint) const;
  Eigen::VectorXd lower() const;  ///< (24) rad
  Eigen::VectorXd upper() const;  ///< (24) rad
  double total_mass() const;
};

/// The right Shadow Hand (built once, immutable).
const HandModel& shadow_hand();

/// One closed mesh per link (24, in joint order), in the link frame: the link's collision
/// primitives (boxes, capsules, spheres, cylinders) tessellated, so the renderer draws exactly the
/// geometry the simulator collides. Palm and wrist are dark grey, fingers and thumb lighter;
/// `detail` >= 1 scales the tessellation (segments around a capsule = 12 * detail).
std::vector<Mesh> hand_link_meshes(const HandModel& model, int detail = 1);

/// Forward kinematics: the world pose of every link frame for joint positions q (dim 24, rad)
/// and the base (forearm) pose. `out` gets 24 isometries.
void hand_forward_kinematics(const HandModel& model, const Eigen::Isometry3d& base,
                             const Eigen::VectorXd& q, std::vector<Eigen::Isometry3d>* out);

}  // namespace reorient
