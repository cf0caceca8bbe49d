// A trained policy of any method read back from its checkpoint, for the kinds that run one
// without training it (policy.eval, sim.interactive): the checkpoint's format says whether it is
// a distilled student (engine/learn/student_policy.h) or an actor-critic (teacher, ours), whose
// header names its method and, for "ours", its frozen encoder.
//
//   LoadedPolicy p = load_any_policy(cfg.checkpoint, cfg.encoder.checkpoint, cfg.vision,
//                                    {object}, ctx);
//   PolicyEnv penv = make_policy_env(p.inputs.method, env_cfg, p.inputs.vision,
//                                    p.inputs.encoder, p.inputs.encoder_path, "config.env");
//   p.check(penv);                        // RunError: trained on another observation
//   eval::ActFn act = p.actions(penv);    // the mean (or a sample) per step
#pragma once

#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/eval/policy_eval.h"
#include "engine/jobs/policy_env.h"
#include "engine/learn/ppo_modules.h"
#include "engine/learn/student_policy.h"

namespace reorient {

struct LoadedPolicy {
  std::string checkpoint;
  learn::ActorCritic model{nullptr};     ///< teacher, ours
  learn::StudentPolicy student{nullptr};  ///< student
  /// The method, its encoder ("ours") and the vision config (num_points resolved).
  PolicyInputs inputs;
  json meta;  ///< the checkpoint's header

  PolicyMethod method() const { return inputs.method; }
  /// RunError naming the checkpoint when `penv` gives another actor or critic width than the
  /// policy was trained on.
  void check(PolicyEnv& penv) const;
  /// The policy's actions on `penv`'s steps (penv must outlive the function).
  eval::ActFn actions(PolicyEnv& penv) const;
};

/// Reads `checkpoint` (any method). `encoder_override` (may be empty) replaces an "ours"
/// policy's encoder (same architecture and weights); `vision` is the run's vision config (a
/// student's rows per cloud block come from its header); `objects` are checked against the
/// encoder's. Throws RunError / ConfigError naming what is wrong.
LoadedPolicy load_any_policy(const std::string& checkpoint, const std::string& encoder_override,
                             const VisionConfig& vision, const std::vector<std::string>& objects,
                             RunContext& ctx);

}  // namespace reorient
