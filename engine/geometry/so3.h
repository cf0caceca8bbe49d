// SO(3) on unit quaternions.
//
// Conventions (documented once, used everywhere in reorient):
//  * A quaternion is stored and serialised as (w, x, y, z): scalar first.
//    In memory we use Eigen::Quaterniond, whose constructor takes (w, x, y, z)
//    but whose coeffs() are ordered (x, y, z, w) -- never use coeffs() for I/O;
//    use to_wxyz()/from_wxyz().
//  * Rotations are active and Hamilton: q * p rotates the point p.
//    Composition q_ab = q_a * q_b applies q_b first, then q_a.
//  * q and -q are the same rotation. Canonical form (canonical()) has w >= 0.
//  * Angles are radians; the geodesic distance lies in [0, pi].
#pragma once

#include <Eigen/Geometry>
#include <array>

#include "engine/core/rng.h"

namespace reorient::so3 {

using Quat = Eigen::Quaterniond;

/// (w, x, y, z) <-> Quat. from_wxyz normalises and throws std::invalid_argument on a zero or
/// non-finite quaternion.
std::array<double, 4> to_wxyz(const Quat& q);
Quat from_wxyz(const std::array<double, 4>& wxyz);

/// The same rotation with w >= 0.
Quat canonical(const Quat& q);

/// Angle (rad, [0, pi]) of the rotation q, in the stable form 2*atan2(|v|, |w|).
double angle(const Quat& q);

/// Geodesic distance (rad, [0, pi]) between q1 and q2: angle(q1^-1 * q2). d(q, -q) = 0.
/// Equals 2*arccos|<q1,q2>| but is exact near 0 and near pi.
double geodesic(const Quat& q1, const Quat& q2);

/// Rotation of `angle` rad about `axis` (need not be unit; throws on a zero axis).
Quat from_axis_angle(const Eigen::Vector3d& axis, double angle);

/// Axis (unit) and angle in [0, pi] of q. For the identity the axis is +x.
void to_axis_angle(const Quat& q, Eigen::Vector3d* axis, double* angle);

/// Rotation vector (axis * angle) <-> Quat.
Eigen::Vector3d log(const Quat& q);
Quat exp(const Eigen::Vector3d& rotvec);

/// Uniform (Haar) random rotation, Shoemake's method.
Quat random_uniform(Rng& rng);

/// A uniformly random unit vector in R^3.
Eigen::Vector3d random_axis(Rng& rng);

/// A rotation of exactly `theta` rad (in [0, pi]) about a uniformly random axis.
/// geodesic(identity, result) == theta.
Quat random_at_angle(double theta, Rng& rng);

/// Spherical interpolation along the shortest arc, t in [0, 1].
Quat slerp(const Quat& a, const Quat& b, double t);

}  // namespace reorient::so3
