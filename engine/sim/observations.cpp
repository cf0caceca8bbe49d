#include "engine/sim/observations.h"

#include <algorithm>
#include <stdexcept>

namespace reorient {
namespace {

constexpr int kNumParts = static_cast<int>(ObsPart::kTipWrench) + 1;
constexpr const char* kNames[kNumParts] = {
    "joint_pos", "joint_vel", "tip_pos", "tip_quat", "tip_vel", "actions", "object_pos",
    "object_quat", "object_linvel", "object_angvel", "goal_pos", "goal_quat", "rel_pos",
    "rel_quat", "tip_wrench"};
constexpr int kSizes[kNumParts] = {24, 24, 15, 20, 30, 20, 3, 4, 3, 3, 3, 4, 3, 4, 30};

int part_offset_in_parts(ObsPart p) {
  int off = 0;
  for (int i = 0; i < static_cast<int>(p); ++i) off += kSizes[i];
  return off;
}

}  // namespace

const char* obs_part_name(ObsPart part) { return kNames[static_cast<int>(part)]; }
int obs_part_size(ObsPart part) { return kSizes[static_cast<int>(part)]; }

int ObsLayout::size() const {
  int n = 0;
  for (ObsPart p : parts) n += obs_part_size(p);
  return n;
}

int ObsLayout::offset(ObsPart part) const {
  int off = 0;
  for (ObsPart p : parts) {
    if (p == part) return off;
    off += obs_part_size(p);
  }
  throw std::invalid_argument("observation layout \"" + name + "\" has no part \"" +
                              obs_part_name(part) + "\"");
}

const ObsLayout& proprio_layout() {
  using P = ObsPart;
  static const ObsLayout l{"proprio",
                           {P::kJointPos, P::kJointVel, P::kTipPos, P::kTipQuat, P::kTipVel,
                            P::kActions}};
  return l;
}

const ObsLayout& teacher_layout() {
  using P = ObsPart;
  static const ObsLayout l = [] {
    ObsLayout t{"teacher", proprio_layout().parts};
    for (P p : {P::kObjectPos, P::kObjectQuat, P::kGoalPos, P::kGoalQuat, P::kRelPos,
                P::kRelQuat})
      t.parts.push_back(p);
    return t;
  }();
  return l;
}

const ObsLayout& critic_layout() {
  using P = ObsPart;
  static const ObsLayout l{
      "critic",
      {P::kJointPos, P::kJointVel, P::kObjectPos, P::kObjectQuat, P::kObjectLinVel,
       P::kObjectAngVel, P::kGoalPos, P::kGoalQuat, P::kRelQuat, P::kTipPos, P::kTipQuat,
       P::kTipVel, P::kTipWrench, P::kActions, P::kRelPos}};
  return l;
}

const ObsLayout& obs_layout(const std::string& name) {
  if (name == "proprio") return proprio_layout();
  if (name == "teacher") return teacher_layout();
  if (name == "critic") return critic_layout();
  throw std::invalid_argument("unknown observation layout \"" + name +
                              "\"; valid: proprio, teacher, critic");
}

float* ObsParts::part(ObsPart p) { return data + part_offset_in_parts(p); }
const float* ObsParts::part(ObsPart p) const { return data + part_offset_in_parts(p); }

void write_observation(const ObsLayout& layout, const ObsParts& parts, float* out) {
  for (ObsPart p : layout.parts) {
    const float* src = parts.part(p);
    out = std::copy(src, src + obs_part_size(p), out);
  }
}

}  // namespace reorient
