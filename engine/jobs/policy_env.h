// What a policy method runs on, shared by the job kinds that train, evaluate or roll out
// policies: the method's env (SimVecEnv, or VisionVecEnv for the point-cloud methods) and actor
// input, the frozen encoder checked before anything runs, and the method and encoder of a
// policy checkpoint read back from its header.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/jobs/estimator_vec_env.h"
#include "engine/jobs/sim_vec_env.h"
#include "engine/jobs/vision_vec_env.h"
#include "engine/learn/ppo_actor_input.h"
#include "engine/nn/encoder.h"

namespace reorient {

namespace learn {
class FrozenEncoderActorInput;
}

/// What the actor of a policy reads. "teacher": the privileged 154-dim teacher layout; "ours":
/// proprioception + frozen embeddings of the current and goal clouds + their centroids;
/// "student": proprioception + the fused current and goal clouds through its own PointNet++,
/// distilled from a teacher (engine/learn/distillation.h).
enum class PolicyMethod { kTeacher, kOurs, kStudent };
REORIENT_ENUM_NAMES(PolicyMethod, {PolicyMethod::kTeacher, "teacher"}, {PolicyMethod::kOurs, "ours"},
                    {PolicyMethod::kStudent, "student"})

/// The frozen encoder of a point-cloud policy, checked before anything runs: the file exists and
/// is an encoder (RunError naming `field` and the file otherwise); the task's object is one it
/// was trained on (when it records its objects); `vision->num_points` is resolved to (or must
/// equal) its point count.
nn::PointNet2Encoder load_frozen_encoder(const std::string& path, const std::string& field,
                                         const std::string& object, VisionConfig* vision,
                                         const std::string& vision_field, RunContext& ctx);

/// The env and the actor input of a method.
struct PolicyEnv {
  std::unique_ptr<SimVecEnv> sim;
  std::unique_ptr<VisionVecEnv> vision;
  std::unique_ptr<EstimatorVecEnv> estimated;  ///< the teacher on estimated poses
  std::unique_ptr<learn::ActorInput> input;
  learn::FrozenEncoderActorInput* ours = nullptr;

  learn::VecEnv& env() {
    if (sim) return *sim;
    if (estimated) return *estimated;
    return *vision;
  }
  EnvPool& pool() { return sim ? sim->pool() : estimated ? estimated->pool() : vision->pool(); }
  /// The current state's observations without stepping (after a change between steps).
  learn::VecStep observe() {
    return sim ? sim->observe() : estimated ? estimated->observe() : vision->observe();
  }
};

/// `encoder` (null for the teacher) is shared, not copied: every input built on it is frozen.
/// The student's env has no ActorInput (`input` null): its network reads VecStep itself.
PolicyEnv make_policy_env(PolicyMethod method, const EnvPoolConfig& env_cfg,
                          const VisionConfig& vision, const nn::PointNet2Encoder& encoder,
                          const std::string& encoder_path, const std::string& path);

/// The teacher's env with the object pose fields of its actor observation estimated from the
/// cameras (engine/jobs/estimator_vec_env.h); `vision.num_points` 0 means 1024.
PolicyEnv make_estimator_policy_env(const EnvPoolConfig& env_cfg, VisionConfig vision,
                                    const perception::PoseEstimatorConfig& estimator,
                                    const std::string& path);

/// The method of a policy checkpoint and, for "ours", the encoder it was trained with (its
/// header's, or `encoder_override` when given, which must have the same architecture and weights
/// fingerprint), loaded and checked against every object in `objects`.
struct PolicyInputs {
  PolicyMethod method = PolicyMethod::kTeacher;
  nn::PointNet2Encoder encoder{nullptr};
  std::string encoder_path;
  VisionConfig vision;  ///< num_points resolved
};
PolicyInputs policy_inputs_of(const json& header, const std::string& checkpoint,
                              const std::string& encoder_override, const VisionConfig& vision,
                              const std::vector<std::string>& objects, RunContext& ctx);

}  // namespace reorient
