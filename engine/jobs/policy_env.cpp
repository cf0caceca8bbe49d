#include "engine/jobs/policy_env.h"

#include <algorithm>
#include <filesystem>

#include "engine/core/error.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/frozen_encoder_input.h"

namespace reorient {

nn::PointNet2Encoder load_frozen_encoder(const std::string& path, const std::string& field,
                                         const std::string& object, VisionConfig* vision,
                                         const std::string& vision_field, RunContext& ctx) {
  if (path.empty()) throw ConfigError(field, "method 'ours' needs an encoder checkpoint");
  if (!std::filesystem::is_regular_file(path))
    throw RunError(field + ": the encoder checkpoint '" + path + "' does not exist");
  nn::PointNet2Encoder enc = learn::load_encoder(path);
  const json meta = learn::read_checkpoint_meta(path);
  if (meta.contains("objects") && meta["objects"].is_array()) {
    const auto& objs = meta["objects"];
    if (std::find(objs.begin(), objs.end(), object) == objs.end())
      throw RunError("encoder checkpoint '" + path + "' was trained on " + objs.dump() +
                     ", not on the task's object '" + object + "'");
  } else {
    ctx.log("warning: encoder checkpoint '" + path +
            "' records no object set; the task's object '" + object + "' is not checked");
  }
  const auto& ec = enc->config();
  if (ec.in_channels != 6)
    throw RunError("encoder checkpoint '" + path + "' reads " + std::to_string(ec.in_channels) +
                   " channels per point; the cameras give 6 (xyz rgb)");
  if (vision->num_points == 0) {
    vision->num_points = ec.num_points;
  } else if (vision->num_points != ec.num_points) {
    throw RunError(vision_field + ".num_points is " + std::to_string(vision->num_points) +
                   " but encoder checkpoint '" + path + "' reads " +
                   std::to_string(ec.num_points) + " points per cloud");
  }
  return enc;
}

PolicyEnv make_policy_env(PolicyMethod method, const EnvPoolConfig& env_cfg,
                          const VisionConfig& vision, const nn::PointNet2Encoder& encoder,
                          const std::string& encoder_path, const std::string& path) {
  PolicyEnv p;
  if (method == PolicyMethod::kTeacher) {
    p.sim = std::make_unique<SimVecEnv>(env_cfg, path);
    p.input = std::make_unique<learn::IdentityActorInput>(p.sim->spec(), "teacher");
  } else if (method == PolicyMethod::kStudent) {
    p.vision = std::make_unique<VisionVecEnv>(env_cfg, vision, path, "config.vision");
  } else {
    p.vision = std::make_unique<VisionVecEnv>(env_cfg, vision, path, "config.vision");
    auto in = std::make_unique<learn::FrozenEncoderActorInput>(p.vision->spec(), encoder,
                                                               encoder_path);
    p.ours = in.get();
    p.input = std::move(in);
  }
  return p;
}

PolicyEnv make_estimator_policy_env(const EnvPoolConfig& env_cfg, VisionConfig vision,
                                    const perception::PoseEstimatorConfig& estimator,
                                    const std::string& path) {
  if (vision.num_points == 0) vision.num_points = 1024;
  PolicyEnv p;
  p.estimated = std::make_unique<EstimatorVecEnv>(env_cfg, vision, estimator, /*substitute=*/true,
                                                  path, "config.vision");
  p.input = std::make_unique<learn::IdentityActorInput>(p.estimated->spec(), "teacher");
  return p;
}

PolicyInputs policy_inputs_of(const json& meta, const std::string& checkpoint,
                              const std::string& encoder_override, const VisionConfig& vision,
                              const std::vector<std::string>& objects, RunContext& ctx) {
  PolicyInputs in;
  in.vision = vision;
  const std::string input_name = meta.value("actor_input", std::string("identity"));
  if (input_name == "identity") return in;
  if (input_name != "ours")
    throw RunError("checkpoint " + checkpoint + " has actor input '" + input_name +
                   "', which this reorient cannot build");
  in.method = PolicyMethod::kOurs;
  const json ic = meta.value("actor_input_config", json::object());
  in.encoder_path = encoder_override.empty() ? ic.value("encoder_checkpoint", std::string())
                                             : encoder_override;
  for (std::size_t k = 0; k < objects.size(); ++k) {
    VisionConfig v = vision;
    nn::PointNet2Encoder e = load_frozen_encoder(in.encoder_path, "config.encoder.checkpoint",
                                                 objects[k], &v, "config.vision", ctx);
    if (k == 0) in.encoder = e, in.vision = v;
  }
  if (!in.encoder) throw RunError("no objects to evaluate policy " + checkpoint + " on");
  if (ic.contains("encoder") && ic["encoder"] != config::to_json(in.encoder->config()))
    throw RunError("encoder checkpoint '" + in.encoder_path +
                   "' has another architecture than the encoder policy '" + checkpoint +
                   "' was trained with (" + ic["encoder"].dump() + ")");
  if (ic.contains("encoder_fingerprint") &&
      ic["encoder_fingerprint"] != learn::encoder_fingerprint(in.encoder))
    throw RunError("encoder checkpoint '" + in.encoder_path +
                   "' has other weights than the encoder policy '" + checkpoint +
                   "' was trained with (fingerprint " + ic["encoder_fingerprint"].dump() +
                   " vs " + learn::encoder_fingerprint(in.encoder).dump() + ")");
  ctx.log("policy method ours: encoder " + in.encoder_path);
  return in;
}

}  // namespace reorient
