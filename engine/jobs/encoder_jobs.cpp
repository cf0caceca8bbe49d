#include "engine/nn/threads.h"
#include "engine/jobs/encoder_jobs.h"

#include <chrono>

#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/jobs/registry.h"
#include "engine/learn/checkpoint.h"

namespace reorient {
namespace {

const std::vector<std::string> kBenchmarkObjects = {"peach", "pear", "rubiks_cube", "tuna_can"};

json headline(const eval::EvalReport& r) {
  json h = json::object();
  const json all = r.to_json();
  for (const auto& cell : all["pooled"]) {
    char key[64];
    std::snprintf(key, sizeof key, "occ%.1f", cell["occlusion"].get<double>());
    h[key] = {{"pearson", cell["pearson"]}, {"spearman", cell["spearman"]}, {"mae_rad", cell["mae_rad"]}};
  }
  return h;
}

void metrics_of(RunContext& ctx, std::int64_t step, const eval::EvalReport& r, const std::string& prefix) {
  const json all = r.to_json();
  for (const auto& cell : all["pooled"]) {
    char name[96];
    std::snprintf(name, sizeof name, "%spearson_occ%.1f", prefix.c_str(), cell["occlusion"].get<double>());
    if (cell["pearson"].is_number()) ctx.metric(step, name, cell["pearson"].get<double>());
    std::snprintf(name, sizeof name, "%smae_occ%.1f", prefix.c_str(), cell["occlusion"].get<double>());
    if (cell["mae_rad"].is_number()) ctx.metric(step, name, cell["mae_rad"].get<double>());
  }
}

void publish_plots(RunContext& ctx, const std::vector<std::string>& files, std::int64_t step) {
  for (const auto& f : files) {
    ctx.artifact(f);
    if (f.size() > 4 && f.substr(f.size() - 4) == ".png") {
      Snapshot s;
      s.kind = Snapshot::Kind::kPlot;
      s.name = f.substr(0, f.size() - 4);
      s.step = step;
      s.mime = "image/png";
      s.bytes = read_file(ctx.artifacts_dir() / f);
      ctx.snapshot(s);
    }
  }
}

}  // namespace

void run_encoder_train(const EncoderTrainJobConfig& cfg, RunContext& ctx) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::string> warnings;
  learn::EncoderTrainer trainer(cfg.train, learn::load_training_objects(cfg.train, &warnings));
  for (const auto& w : warnings) ctx.log("warning: " + w);
  if (const auto from = ctx.resume_from()) {
    trainer.resume(*from);
    ctx.log("resumed from " + from->string() + " at epoch " + std::to_string(trainer.epoch()) +
            " step " + std::to_string(trainer.step_in_epoch()));
  }
  const nn::EncoderConfig arch = cfg.train.architecture();
  ctx.log("encoder: " + std::to_string(arch.stages.size()) + " SA stages, " +
          std::to_string(arch.num_points) + " points, " +
          std::to_string(nn::encoder_macs(arch) / 1000000) + " MMAC per cloud; " +
          std::to_string(trainer.steps_per_epoch()) + " steps per epoch");

  eval::EncoderEvalSettings quick = cfg.eval.final_eval;
  quick.pairs_per_object = cfg.eval.quick_pairs_per_object;
  auto on_epoch = [&](const learn::EpochEnd& e) {
    const bool last = e.epoch + 1 == cfg.train.epochs;
    if (cfg.eval.every_epochs > 0 && (e.epoch + 1) % cfg.eval.every_epochs == 0 && !last) {
      const auto r = eval::evaluate_encoder(trainer.model(), trainer.sampler(), quick);
      metrics_of(ctx, e.step, r, "eval_");
    }
  };
  const bool done = trainer.train(ctx, on_epoch);
  if (!done) return;  // stopped: the checkpoint is written, the job ends cancelled

  const auto enc_path = ctx.artifacts_dir() / "encoder.pt";
  learn::save_checkpoint(enc_path, *trainer.model(), nullptr,
                         json{{"format", "reorient.encoder/1"}, {"encoder", config::to_json(arch)}});
  ctx.artifact("encoder.pt");
  learn::export_state_dict(ctx.artifacts_dir() / "encoder_state_dict.pt", *trainer.model());
  ctx.artifact("encoder_state_dict.pt");
  const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  ctx.progress(1.0, "final evaluation");
  const auto report = eval::evaluate_encoder(trainer.model(), trainer.sampler(), cfg.eval.final_eval);
  metrics_of(ctx, trainer.global_step(), report, "eval_");
  publish_plots(ctx, eval::write_eval_outputs(report, ctx.artifacts_dir()), trainer.global_step());
  json summary = json::object();
  summary["train_seconds"] = train_s;
  summary["steps"] = trainer.global_step();
  summary["epochs"] = cfg.train.epochs;
  summary["encoder_macs_per_cloud"] = nn::encoder_macs(arch);
  summary["trained"] = headline(report);
  summary["evaluation"] = report.to_json();
  if (cfg.eval.compare_untrained) {
    torch::manual_seed(cfg.train.seed);
    nn::PointNet2Encoder untrained(arch, "config.encoder");
    const auto base = eval::evaluate_encoder(untrained, trainer.sampler(), cfg.eval.final_eval);
    publish_plots(ctx, eval::write_eval_outputs(base, ctx.artifacts_dir(), "untrained_"),
                  trainer.global_step());
    summary["untrained"] = headline(base);
  }
  ctx.summary(summary);
}

void EncoderEvalJobConfig::validate(const std::string& path) const {
  if (objects.empty() && mesh_paths.empty())
    throw ConfigError(path + ".objects", "no objects to evaluate (objects and mesh_paths empty)");
  occlusion.validate(path + ".occlusion");
}

void run_encoder_eval(const EncoderEvalJobConfig& cfg, RunContext& ctx) {
  nn::set_torch_threads(cfg.threads);
  nn::PointNet2Encoder model = learn::load_encoder(cfg.checkpoint);
  const nn::EncoderConfig arch = model->config();

  learn::EncoderTrainConfig objs;
  objs.objects = cfg.objects;
  objs.mesh_paths = cfg.mesh_paths;
  std::vector<std::string> warnings;
  std::vector<ObjectModel> objects = learn::load_training_objects(objs, &warnings);
  for (const auto& w : warnings) ctx.log("warning: " + w);
  std::vector<const ObjectModel*> ptrs;
  for (const auto& o : objects) ptrs.push_back(&o);
  learn::PairSampler sampler(ptrs, arch.num_points, 16, cfg.occlusion, cfg.augment);
  ctx.progress(0.0, "evaluating");
  const auto report = eval::evaluate_encoder(model, sampler, cfg.settings);
  metrics_of(ctx, 0, report, "eval_");
  publish_plots(ctx, eval::write_eval_outputs(report, ctx.artifacts_dir()), 0);
  json summary = json::object();
  summary["checkpoint"] = cfg.checkpoint;
  summary["headline"] = headline(report);
  summary["evaluation"] = report.to_json();
  ctx.summary(summary);
  ctx.progress(1.0, "done");
}

void register_encoder_kinds(JobRegistry* r) {
  r->add<EncoderTrainJobConfig>(
      "encoder.train",
      "Train the rotation-aware PointNet++ encoder (metric loss, occlusion curriculum) and evaluate it",
      run_encoder_train);
  r->add<EncoderEvalJobConfig>(
      "encoder.eval",
      "Evaluate an encoder checkpoint: latent distance vs geodesic angle per object and occlusion",
      run_encoder_eval);
}

}  // namespace reorient
