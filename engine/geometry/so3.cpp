#include "engine/geometry/so3.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "engine/core/numbers.h"

namespace reorient::so3 {
namespace {

// |v| of the vector part.
double vec_norm(const Quat& q) { return q.vec().norm(); }

}  // namespace

std::array<double, 4> to_wxyz(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }

Quat from_wxyz(const std::array<double, 4>& wxyz) {
  for (double c : wxyz) {
    if (!std::isfinite(c)) {
      throw std::invalid_argument("so3::from_wxyz: quaternion has a non-finite component");
    }
  }
  Quat q(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
  // Scale by the largest magnitude first so that tiny or huge inputs neither under- nor overflow.
  const double m = q.coeffs().cwiseAbs().maxCoeff();
  if (!(m > 0.0)) throw std::invalid_argument("so3::from_wxyz: zero quaternion is not a rotation");
  q.coeffs() /= m;
  q.normalize();
  return q;
}

Quat canonical(const Quat& q) {
  if (q.w() < 0.0) return Quat(-q.w(), -q.x(), -q.y(), -q.z());
  return q;
}

double angle(const Quat& q) { return 2.0 * std::atan2(vec_norm(q), std::abs(q.w())); }

double geodesic(const Quat& q1, const Quat& q2) {
  // The conjugate is the inverse for unit quaternions; atan2 is scale-invariant anyway.
  return angle(q1.conjugate() * q2);
}

Quat from_axis_angle(const Eigen::Vector3d& axis, double angle) {
  const double n = axis.norm();
  if (!(n > 0.0) || !std::isfinite(n)) {
    throw std::invalid_argument("so3::from_axis_angle: axis must be non-zero and finite");
  }
  if (!std::isfinite(angle)) {
    throw std::invalid_argument("so3::from_axis_angle: angle must be finite");
  }
  const double h = 0.5 * angle;
  const Eigen::Vector3d v = std::sin(h) / n * axis;
  return Quat(std::cos(h), v.x(), v.y(), v.z());
}

void to_axis_angle(const Quat& q, Eigen::Vector3d* axis, double* angle) {
  const Quat c = canonical(q);
  const double vn = vec_norm(c);
  *angle = 2.0 * std::atan2(vn, c.w());
  if (vn > 0.0) {
    *axis = c.vec() / vn;
  } else {
    *axis = Eigen::Vector3d::UnitX();
  }
}

Eigen::Vector3d log(const Quat& q) {
  Eigen::Vector3d axis;
  double a = 0.0;
  to_axis_angle(q, &axis, &a);
  return axis * a;
}

Quat exp(const Eigen::Vector3d& rotvec) {
  const double theta = rotvec.norm();
  if (!std::isfinite(theta)) {
    throw std::invalid_argument("so3::exp: rotation vector must be finite");
  }
  const double h = 0.5 * theta;
  // sin(h) / theta, with its Taylor series where the quotient loses precision.
  const double s = theta < 1e-4 ? 0.5 - theta * theta / 48.0 : std::sin(h) / theta;
  Quat q(std::cos(h), s * rotvec.x(), s * rotvec.y(), s * rotvec.z());
  q.normalize();
  return q;
}

Quat random_uniform(Rng& rng) {
  const double u1 = rng.uniform();
  const double u2 = rng.uniform();
  const double u3 = rng.uniform();
  const double a = std::sqrt(1.0 - u1);
  const double b = std::sqrt(u1);
  const double t2 = 2.0 * kPi * u2;
  const double t3 = 2.0 * kPi * u3;
  Quat q(a * std::sin(t2), a * std::cos(t2), b * std::sin(t3), b * std::cos(t3));
  q.normalize();
  return q;
}

Eigen::Vector3d random_axis(Rng& rng) {
  for (;;) {
    const Eigen::Vector3d g(rng.normal(), rng.normal(), rng.normal());
    const double n = g.norm();
    if (n > 1e-12) return g / n;
  }
}

Quat random_at_angle(double theta, Rng& rng) {
  if (!(theta >= 0.0 && theta <= kPi)) {
    throw std::invalid_argument("so3::random_at_angle: theta must be in [0, pi], got " +
                                std::to_string(theta));
  }
  const Eigen::Vector3d axis = random_axis(rng);
  const double h = 0.5 * theta;
  const Eigen::Vector3d v = std::sin(h) * axis;
  return Quat(std::cos(h), v.x(), v.y(), v.z());
}

Quat slerp(const Quat& a, const Quat& b, double t) {
  // a * exp(t * log(a^-1 b)) along the shortest arc; exact at both ends and stable for a ~ b.
  const Quat rel = canonical(a.conjugate() * b);
  if (t == 0.0) return a;
  if (t == 1.0) return b;
  Quat out = a * exp(t * log(rel));
  out.normalize();
  return out;
}

}  // namespace reorient::so3
