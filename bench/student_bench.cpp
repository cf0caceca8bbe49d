// reorient bench student: what the distilled student costs per sample -- a DAgger update
// (forward + backward + Adam over a mini-batch of fused clouds) and an acting forward (no
// grad, one cloud per env) -- per preset, against the frozen small encoder's inference per
// cloud in the same run (what the ours policy pays per env step instead).
#include <torch/torch.h>

#include <cstdio>
#include <string>

#include "bench/benchmarks.h"
#include "engine/learn/student_policy.h"
#include "engine/nn/encoder.h"
#include "engine/nn/threads.h"

namespace reorient::bench {

int bench_student(const std::vector<std::string>& args) {
  std::vector<std::string> presets = {"small", "paper"};
  int batch = 256, envs = 64;
  double seconds = 2.0;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const bool has = i + 1 < args.size();
    if (args[i] == "--presets" && has) presets = comma_list(args[++i]);
    else if (args[i] == "--batch" && has) batch = whole_number(args[++i]);
    else if (args[i] == "--envs" && has) envs = whole_number(args[++i]);
    else if (args[i] == "--seconds" && has) seconds = std::stod(args[++i]);
    else {
      std::fprintf(stderr, "bench student: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  const int threads = nn::set_torch_threads(0);
  // The baseline: the small encoder's inference on one cloud per env (its fast path).
  torch::manual_seed(0);
  nn::PointNet2Encoder enc(nn::encoder_preset(Preset::kSmall));
  enc->eval();
  const torch::Tensor ex = torch::rand({envs, enc->config().num_points, 6}) * 0.05;
  const double enc_s = time_per_call(
      [&] {
        torch::NoGradGuard ng;
        enc->forward(ex);
      },
      seconds);
  const double enc_per_cloud = enc_s / envs;
  emit("student", {{"baseline", "small encoder inference"}, {"threads", threads}, {"envs", envs},
                   {"clouds_per_s", 1.0 / enc_per_cloud}});
  for (const std::string& name : presets) {
    const Preset preset = parse_enum<Preset>(name, "--presets");
    const learn::StudentNetConfig cfg = learn::student_preset(preset);
    const int rows = preset == Preset::kPaper ? 2048 : 512;
    torch::manual_seed(0);
    learn::StudentPolicy student(133, 20, cfg);
    torch::optim::Adam opt(student->parameters(), 5e-4);
    auto cloud = [&](int b) {
      learn::StudentCloud c;
      c.points = torch::rand({b, rows, 6}) * 0.05;
      c.mask = torch::ones({b, rows}, torch::kUInt8);
      c.mask.narrow(1, rows / 2 - rows / 8, rows / 8).zero_();  // some padding
      return c;
    };
    const learn::StudentCloud train_in = cloud(batch), act_in = cloud(envs);
    const torch::Tensor p_train = torch::randn({batch, 133}), p_act = torch::randn({envs, 133});
    const torch::Tensor labels = torch::rand({batch, 20}) * 2 - 1;
    const double update_s = time_per_call(
        [&] {
          auto [mean, std] = student->distribution(p_train, train_in);
          const torch::Tensor loss =
              -learn::ActorCriticImpl::log_prob(mean, std, labels).mean();
          opt.zero_grad();
          loss.backward();
          torch::nn::utils::clip_grad_norm_(student->parameters(), 1.0);
          opt.step();
        },
        seconds);
    const double act_s = time_per_call([&] { student->act_inference(p_act, act_in); }, seconds);
    const double per_sample = update_s / batch, per_act = act_s / envs;
    emit("student",
         {{"preset", name}, {"rows", rows}, {"threads", threads},
          {"multiply_adds_per_cloud", learn::student_macs(cfg, rows)},
          {"update_batch", batch}, {"update_samples_per_s", 1.0 / per_sample},
          {"act_envs", envs}, {"act_clouds_per_s", 1.0 / per_act},
          {"update_sample_vs_encoder_cloud", per_sample / enc_per_cloud},
          {"act_cloud_vs_encoder_cloud", per_act / enc_per_cloud}});
  }
  return 0;
}

}  // namespace reorient::bench
