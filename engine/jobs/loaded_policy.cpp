#include "engine/jobs/loaded_policy.h"

#include "engine/core/error.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/policy_checkpoint.h"

namespace reorient {

LoadedPolicy load_any_policy(const std::string& checkpoint, const std::string& encoder_override,
                             const VisionConfig& vision, const std::vector<std::string>& objects,
                             RunContext& ctx) {
  LoadedPolicy p;
  p.checkpoint = checkpoint;
  if (learn::read_checkpoint_meta(checkpoint).value("format", std::string()) ==
      learn::kStudentCheckpointFormat) {
    // A distilled student: its clouds as it was trained on them (rows per block from its header).
    p.student = learn::load_student(checkpoint, &p.meta);
    p.inputs.method = PolicyMethod::kStudent;
    p.inputs.vision = vision;
    const int rows = p.meta.value("vision", json::object()).value("num_points", 0);
    if (p.inputs.vision.num_points == 0) p.inputs.vision.num_points = rows;
    if (p.inputs.vision.num_points != rows)
      throw RunError("config.vision.num_points is " + std::to_string(p.inputs.vision.num_points) +
                     " but student '" + checkpoint + "' was trained on " + std::to_string(rows) +
                     " rows per cloud block");
    ctx.log("policy method student (teacher " +
            p.meta.value("teacher_checkpoint", std::string("?")) + ")");
  } else {
    p.model = learn::load_policy(checkpoint, &p.meta);
    // The method from the header, with the encoder it was trained with.
    p.inputs = policy_inputs_of(p.meta, checkpoint, encoder_override, vision, objects, ctx);
  }
  return p;
}

void LoadedPolicy::check(PolicyEnv& penv) const {
  const auto spec = penv.env().spec();
  const int actor_dim = student ? student->proprio_dim() : penv.input->dim();
  const int trained_dim = student ? meta.value("proprio_dim", -1) : meta.value("actor_dim", -1);
  if (actor_dim != trained_dim || spec.critic_dim != meta.value("critic_dim", -1))
    throw RunError("checkpoint " + checkpoint + " was trained on actor " +
                   meta.value("actor_layout", std::string("?")) + " (" +
                   std::to_string(meta.value("actor_dim", -1)) + "), this env gives " +
                   spec.actor_layout + " (" + std::to_string(actor_dim) + ")");
}

eval::ActFn LoadedPolicy::actions(PolicyEnv& penv) const {
  return student ? eval::student_actions(student, inputs.vision.rig.target)
                 : eval::actor_critic_actions(model, *penv.input);
}

}  // namespace reorient
