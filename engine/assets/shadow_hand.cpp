#include "engine/assets/shadow_hand.h"

#include <algorithm>
#include <cctype>
#include <stdexcept>

#include "engine/assets/mesh_builders.h"

namespace reorient {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;
using Type = HandShape::Type;

Quaterniond q(double w, double x, double y, double z) {
  return Quaterniond(w, x, y, z).normalized();
}

HandShape shape(Type type, Vector3d size, Vector3d pos = Vector3d::Zero(),
                Quaterniond rot = Quaterniond::Identity()) {
  HandShape s;
  s.type = type;
  s.size = size;
  s.pos = pos;
  s.rot = rot;
  return s;
}
HandShape box(double hx, double hy, double hz, Vector3d pos,
              Quaterniond rot = Quaterniond::Identity()) {
  return shape(Type::kBox, {hx, hy, hz}, pos, rot);
}
HandShape capsule(double r, double half_len, Vector3d pos,
                  Quaterniond rot = Quaterniond::Identity()) {
  return shape(Type::kCapsule, {r, half_len, 0}, pos, rot);
}
HandShape cylinder(double r, double half_len, Vector3d pos,
                   Quaterniond rot = Quaterniond::Identity()) {
  return shape(Type::kCylinder, {r, half_len, 0}, pos, rot);
}
HandShape sphere(double r, Vector3d pos = Vector3d::Zero()) {
  return shape(Type::kSphere, {r, 0, 0}, pos);
}

struct LinkBuilder {
  HandModel* m;
  int add(const std::string& name, int parent, Vector3d pos, Quaterniond rot,
          const std::string& joint, Vector3d axis, double lo, double hi, double mass,
          Vector3d com, Vector3d inertia, std::vector<HandShape> shapes, HandChain chain,
          double effort, bool palm_contact = true) {
    HandLink l;
    l.name = name;
    l.parent = parent;
    l.pos = pos;
    l.rot = rot;
    l.joint = joint;
    l.axis = axis.normalized();
    l.lower = lo;
    l.upper = hi;
    l.mass = mass;
    l.com = com;
    l.inertia = inertia;
    l.shapes = std::move(shapes);
    l.chain = chain;
    l.collides_with_palm = palm_contact;
    l.effort = effort;
    m->links.push_back(std::move(l));
    return static_cast<int>(m->links.size()) - 1;
  }
};

// One of the four fingers: knuckle (J4), proximal (J3), middle (J2), distal (J1, coupled).
// `parent`/`pos` place the knuckle; `abd_axis` is J4's axis (FF, MF: -y; RF, LF: +y).
void add_finger(LinkBuilder* b, const std::string& p, int parent, Vector3d pos, Vector3d abd_axis,
                HandChain chain, double abd_effort, double mcp_effort) {
  const std::string P = [&] {
    std::string s = p;
    for (auto& c : s) c = static_cast<char>(std::toupper(c));
    return s;
  }();
  const Quaterniond id = Quaterniond::Identity();
  const double kPi2 = 1.5708;
  // Knuckle and proximal: MuJoCo inertial frames are 90-degree permutations of the link axes.
  const int knuckle = b->add(p + "knuckle", parent, pos, id, P + "J4", abd_axis, -0.349066,
                             0.349066, 0.008, Vector3d::Zero(), {2.6e-7, 3.2e-7, 2.6e-7},
                             {cylinder(0.009, 0.009, Vector3d::Zero(), q(1, 0, 1, 0))}, chain,
                             abd_effort, false);
  const int proximal = b->add(p + "proximal", knuckle, Vector3d::Zero(), id, P + "J3",
                              Vector3d::UnitX(), -0.261799, kPi2, 0.03, {0, 0, 0.0225},
                              {9.8e-6, 1e-5, 1.8e-6}, {capsule(0.009, 0.02, {0, 0, 0.025})},
                              chain, mcp_effort, false);
  const int middle = b->add(p + "middle", proximal, {0, 0, 0.045}, id, P + "J2",
                            Vector3d::UnitX(), 0, kPi2, 0.017, {0, 0, 0.0125},
                            {2.6e-6, 2.7e-6, 8.7e-7}, {capsule(0.009, 0.0125, {0, 0, 0.0125})},
                            chain, 0.7245);
  // Distal: the Menagerie collides a mesh (f_distal_pst); a capsule of the same length (tip at
  // 26 mm) and radius 8 mm stands in for it.
  const int distal = b->add(p + "distal", middle, {0, 0, 0.025}, id, P + "J1", Vector3d::UnitX(),
                            0, kPi2, 0.013, {0, 0, 0.0130769}, {1.12092e-6, 1.28092e-6, 5.3e-7},
                            {capsule(0.008, 0.0065, {0, 0, 0.0125})}, chain, 0.7245);
  b->m->coupled.emplace_back(distal, middle);
  b->m->fingertips.push_back(distal);
  b->m->tip_offsets.emplace_back(0, 0, 0.026);
}

HandModel build() {
  HandModel m;
  LinkBuilder b{&m};
  const Quaterniond id = Quaterniond::Identity();
  // Wrist: forearm -> wrist (0.01, 0, 0.21301), rotated 90 deg about z; WRJ2 about y.
  const int wrist = b.add(
      "wrist", -1, {0.01, 0, 0.21301}, q(1, 0, 0, 1), "WRJ2", Vector3d::UnitY(), -0.523599,
      0.174533, 0.1, {0, 0, 0.029}, {3.5e-5, 6.4e-5, 4.38e-5},
      {cylinder(0.0135, 0.015, Vector3d::Zero(), q(0.5, 0.5, 0.5, -0.5)),
       cylinder(0.011, 0.005, {-0.026, 0, 0.034}, q(1, 0, 1, 0)),
       cylinder(0.011, 0.005, {0.031, 0, 0.034}, q(1, 0, 1, 0)),
       box(0.0135, 0.009, 0.005, {-0.021, 0, 0.011}, q(0.923879, 0, 0.382684, 0)),
       box(0.0135, 0.009, 0.005, {0.026, 0, 0.01}, q(0.923879, 0, -0.382684, 0))},
      HandChain::kPalm, 4.785);
  m.links[wrist].stiffness = 5.0;
  m.links[wrist].damping = 0.5;
  const int palm = b.add(
      "palm", wrist, {0, 0, 0.034}, id, "WRJ1", Vector3d::UnitX(), -0.698132, 0.488692, 0.3,
      {0, 0, 0.035}, {3.581e-4, 5.287e-4, 1.91e-4},
      {box(0.031, 0.0035, 0.049, {0.011, 0.0085, 0.038}),
       box(0.018, 0.0085, 0.049, {-0.002, -0.0035, 0.038}),
       box(0.013, 0.0085, 0.005, {0.029, -0.0035, 0.082}),
       box(0.013, 0.007, 0.009, {0.0265, -0.001, 0.07}, q(0.987241, 0.0990545, 0.0124467, 0.124052)),
       box(0.0105, 0.0135, 0.012, {0.0315, -0.0085, 0.001}),
       box(0.011, 0.0025, 0.015, {0.0125, -0.015, 0.004}, q(0.971338, 0, 0, -0.237703)),
       box(0.009, 0.012, 0.002, {0.011, 0, 0.089}), box(0.01, 0.012, 0.02, {-0.03, 0, 0.009})},
      HandChain::kPalm, 2.175);
  m.links[palm].stiffness = 5.0;
  m.links[palm].damping = 0.5;
  m.palm = palm;

  add_finger(&b, "ff", palm, {0.033, 0, 0.095}, -Vector3d::UnitY(), HandChain::kFirst, 0.9, 0.9);
  add_finger(&b, "mf", palm, {0.011, 0, 0.099}, -Vector3d::UnitY(), HandChain::kMiddle, 0.9, 0.9);
  add_finger(&b, "rf", palm, {-0.011, 0, 0.095}, Vector3d::UnitY(), HandChain::kRing, 0.9, 0.9);
  const int lfmeta = b.add("lfmetacarpal", palm, {-0.033, 0, 0.02071}, id, "LFJ5",
                           {0.573576, 0, 0.819152}, 0, 0.785398, 0.03, {0, 0, 0.04},
                           {1.45e-5, 1.638e-5, 4.272e-6}, {box(0.011, 0.012, 0.025, {0.002, 0, 0.033})},
                           HandChain::kLittle, 0.9, false);
  add_finger(&b, "lf", lfmeta, {0, 0, 0.06579}, Vector3d::UnitY(), HandChain::kLittle, 0.9, 0.9);

  // Thumb: base rotated 45 deg about y; THJ5 about -z, THJ4, THJ3 about x, THJ2 about -y,
  // distal rotated -90 deg about z, THJ1 about x.
  const int thbase = b.add("thbase", palm, {0.034, -0.00858, 0.029}, q(0.92388, 0, 0.382683, 0),
                           "THJ5", -Vector3d::UnitZ(), -1.0472, 1.0472, 0.01, Vector3d::Zero(),
                           {1.6e-7, 1.6e-7, 1.6e-7}, {sphere(0.013)}, HandChain::kThumb, 2.3722,
                           false);
  const int thprox = b.add("thproximal", thbase, Vector3d::Zero(), id, "THJ4", Vector3d::UnitX(), 0,
                           1.22173, 0.04, {0, 0, 0.019}, {1.36e-5, 1.36e-5, 3.13e-6},
                           {capsule(0.0105, 0.009, {0, 0, 0.02})}, HandChain::kThumb, 1.45, false);
  const int thhub = b.add("thhub", thprox, {0, 0, 0.038}, id, "THJ3", Vector3d::UnitX(), -0.20944,
                          0.20944, 0.005, Vector3d::Zero(), {1e-6, 1e-6, 3e-7}, {sphere(0.011)},
                          HandChain::kThumb, 0.99);
  const int thmid = b.add("thmiddle", thhub, Vector3d::Zero(), id, "THJ2", -Vector3d::UnitY(),
                          -0.698132, 0.698132, 0.02, {0, 0, 0.016}, {5.1e-6, 5.1e-6, 1.21e-6},
                          {capsule(0.009, 0.009, {0, 0, 0.012}), sphere(0.01, {0, 0, 0.03})},
                          HandChain::kThumb, 0.99);
  // Thumb distal: mesh in the Menagerie; a capsule r 9.5 mm, tip at 27.5 mm.
  const int thdist = b.add("thdistal", thmid, {0, 0, 0.032}, q(1, 0, 0, -1), "THJ1",
                           Vector3d::UnitX(), -0.261799, 1.5708, 0.017, {0, 0, 0.0145588},
                           {2.27794e-6, 2.37794e-6, 1e-6}, {capsule(0.0095, 0.0075, {0, 0, 0.0135})},
                           HandChain::kThumb, 0.81);
  m.fingertips.push_back(thdist);
  m.tip_offsets.emplace_back(0, 0, 0.0275);

  const std::vector<int> coupled_distal = [&] {
    std::vector<int> v;
    for (const auto& c : m.coupled) v.push_back(c.first);
    return v;
  }();
  for (int j = 0; j < m.num_joints(); ++j) {
    bool is_coupled = false;
    for (int d : coupled_distal) is_coupled |= d == j;
    if (!is_coupled) m.actuated.push_back(j);
  }
  return m;
}

}  // namespace

int HandModel::joint_index(const std::string& joint) const {
  std::string names;
  for (int i = 0; i < num_joints(); ++i) {
    if (links[i].joint == joint) return i;
    names += (i ? ", " : "") + links[i].joint;
  }
  throw std::invalid_argument("unknown hand joint \"" + joint + "\"; valid: " + names);
}

Eigen::VectorXd HandModel::lower() const {
  Eigen::VectorXd v(num_joints());
  for (int i = 0; i < num_joints(); ++i) v[i] = links[i].lower;
  return v;
}

Eigen::VectorXd HandModel::upper() const {
  Eigen::VectorXd v(num_joints());
  for (int i = 0; i < num_joints(); ++i) v[i] = links[i].upper;
  return v;
}

double HandModel::total_mass() const {
  double m = 0;
  for (const auto& l : links) m += l.mass;
  return m;
}

const HandModel& shadow_hand() {
  static const HandModel model = build();
  return model;
}

std::vector<Mesh> hand_link_meshes(const HandModel& model, int detail) {
  const int seg = 12 * std::max(1, detail), rings = 4 * std::max(1, detail);
  const Eigen::Vector3f palm_color(0.28f, 0.29f, 0.32f), finger_color(0.62f, 0.63f, 0.66f);
  std::vector<Mesh> out;
  out.reserve(model.links.size());
  for (const HandLink& l : model.links) {
    Mesh link;
    link.default_color = l.chain == HandChain::kPalm ? palm_color : finger_color;
    for (const HandShape& s : l.shapes) {
      const Eigen::Vector3f size = s.size.cast<float>();
      Mesh m;
      switch (s.type) {
        case Type::kBox: m = mesh_build::box(2 * size); break;
        case Type::kCapsule: m = mesh_build::capsule(size[0], -size[1], size[1], rings, seg); break;
        case Type::kSphere: m = mesh_build::ellipsoid(Eigen::Vector3f::Constant(size[0]), 2 * rings, seg); break;
        case Type::kCylinder: m = mesh_build::cylinder(size[0], -size[1], size[1], seg); break;
        case Type::kHull: throw std::logic_error("hand_link_meshes: hull shapes are for objects");
      }
      transform(&m, s.rot.toRotationMatrix().cast<float>(), s.pos.cast<float>());
      m.default_color = link.default_color;
      append(&link, m);
    }
    out.push_back(std::move(link));
  }
  return out;
}

void hand_forward_kinematics(const HandModel& model, const Eigen::Isometry3d& base,
                             const Eigen::VectorXd& q, std::vector<Eigen::Isometry3d>* out) {
  if (q.size() != model.num_joints())
    throw std::invalid_argument("hand_forward_kinematics: q has " + std::to_string(q.size()) +
                                " entries, expected " + std::to_string(model.num_joints()));
  out->resize(model.links.size());
  for (std::size_t i = 0; i < model.links.size(); ++i) {
    const HandLink& l = model.links[i];
    const Eigen::Isometry3d& parent = l.parent < 0 ? base : (*out)[l.parent];
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.translate(l.pos);
    local.rotate(l.rot);
    local.rotate(Eigen::AngleAxisd(q[i], l.axis));
    (*out)[i] = parent * local;
  }
}

}  // namespace reorient
