#include "engine/nn/threads.h"
#include "engine/jobs/encoder_jobs.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "engine/assets/objects.h"
#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/jobs/in_hand_pair_source.h"
#include "engine/jobs/registry.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/rendered_pairs.h"

namespace reorient {
namespace {

const std::vector<std::string> kBenchmarkObjects = {"peach", "pear", "rubiks_cube", "tuna_can"};

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// Pooled figures per occlusion level: {"occ0.0": {"pearson", "spearman", "mae_rad"}, ...}.
json headline(const eval::EvalReport& r) {
  json h = json::object();
  for (double level : r.levels()) {
    const eval::EvalCell p = r.pooled(level);
    char key[64];
    std::snprintf(key, sizeof key, "occ%.1f", level);
    h[key] = {{"pearson", finite_or_null(p.pearson)},
              {"spearman", finite_or_null(p.spearman)},
              {"mae_rad", finite_or_null(p.mae)}};
  }
  return h;
}

void metrics_of(RunContext& ctx, std::int64_t step, const eval::EvalReport& r,
                const std::string& prefix) {
  for (double level : r.levels()) {
    const eval::EvalCell p = r.pooled(level);
    char name[96];
    std::snprintf(name, sizeof name, "%spearson_occ%.1f", prefix.c_str(), level);
    if (std::isfinite(p.pearson)) ctx.metric(step, name, p.pearson);
    std::snprintf(name, sizeof name, "%smae_occ%.1f", prefix.c_str(), level);
    if (std::isfinite(p.mae)) ctx.metric(step, name, p.mae);
  }
}

/// The evaluation's files as artifacts, its PNG plots also as snapshots.
void publish_plots(RunContext& ctx, const std::vector<std::string>& files, std::int64_t step) {
  for (const auto& f : files) {
    if (f.size() > 4 && f.substr(f.size() - 4) == ".png")
      publish_image(ctx, Snapshot::Kind::kPlot, f, read_file(ctx.artifacts_dir() / f), step);
    else
      ctx.artifact(f);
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
                         json{{"format", "reorient.encoder/1"},
                              {"encoder", config::to_json(arch)},
                              {"objects", cfg.train.objects}});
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
  if (cfg.in_hand.pairs.states > 0) {
    // The policy's comparison: in-hand fused clouds against goal clouds from the mesh.
    VisionConfig vision = cfg.in_hand.vision;
    if (vision.num_points == 0) vision.num_points = arch.num_points;
    json in_hand = json::object();
    for (std::size_t k = 0; k < cfg.in_hand.objects.size(); ++k) {
      const std::string& object = cfg.in_hand.objects[k];
      ctx.progress(0.5 + 0.5 * k / cfg.in_hand.objects.size(), "in-hand pairs of " + object);
      const InHandPairs p =
          sample_in_hand_pairs(object, cfg.in_hand.pairs, vision, "config.in_hand");
      const eval::InHandResolution r = eval::in_hand_resolution(
          model, p.current, p.current2, p.goal, p.goal_same, p.angle, cfg.settings.batch_size);
      json j = r.to_json();
      j["dropped_states"] = p.dropped;
      j["sensor"] = enum_name(vision.sensor);
      in_hand[object] = j;
      const std::string m = "in_hand_" + object + "_";
      ctx.metric(0, m + "pearson", r.pearson);
      ctx.metric(0, m + "spearman_small", r.spearman_small);
      ctx.metric(0, m + "auc", r.auc);
      ctx.metric(0, m + "self_noise", r.self_noise);
      char line[320];
      std::snprintf(line, sizeof line,
                    "in hand, %s: %ld pairs, pearson %.3f, spearman %.3f (d_R <= 0.5: %.3f), "
                    "AUC d_R<0.1 vs 0.2-0.4 %.3f, latent at 0.1 rad %.3f, self-noise %.3f, "
                    "gap at d_R=0 %.3f",
                    object.c_str(), r.pairs, r.pearson, r.spearman, r.spearman_small, r.auc,
                    r.latent_at_0_1, r.self_noise, r.zero_gap);
      ctx.log(line);
    }
    summary["in_hand"] = in_hand;
    write_file_atomic(ctx.artifacts_dir() / "in_hand.json", in_hand.dump(2));
    ctx.artifact("in_hand.json");
  }
  ctx.summary(summary);
  ctx.progress(1.0, "done");
}

void EncoderFinetuneConfig::validate(const std::string& path) const {
  if (source == FinetuneSource::kRendered && dataset.empty())
    throw ConfigError(path + ".dataset", "source 'rendered' needs a rendered_clouds.bin");
}

namespace {

/// encoder.finetune on in-hand pairs mixed with mesh pairs; held-out in-hand resolution before
/// and after.
void finetune_in_hand(const EncoderFinetuneConfig& cfg, nn::PointNet2Encoder model,
                      RunContext& ctx) {
  const nn::EncoderConfig arch = model->config();
  const FinetuneInHandConfig& ih = cfg.in_hand;
  VisionConfig vision = ih.vision;
  if (vision.num_points == 0) vision.num_points = arch.num_points;
  if (vision.num_points != arch.num_points)
    throw RunError("config.in_hand.vision.num_points is " + std::to_string(vision.num_points) +
                   " but encoder checkpoint '" + cfg.checkpoint + "' reads " +
                   std::to_string(arch.num_points) + " points");
  // The encoder's own objects give the mesh pairs; the in-hand objects join its object list.
  json objects = learn::read_checkpoint_meta(cfg.checkpoint).value("objects", json::array());
  std::vector<const ObjectModel*> mesh_objects;
  for (const auto& o : objects) mesh_objects.push_back(&library_object(o.get<std::string>()));
  if (mesh_objects.empty() && ih.mesh_per_batch > 0)
    ctx.log("warning: encoder checkpoint '" + cfg.checkpoint +
            "' records no objects: no mesh pairs are mixed in");
  for (const std::string& o : ih.objects)
    if (std::find(objects.begin(), objects.end(), o) == objects.end()) objects.push_back(o);

  InHandPairSource::Settings st;
  st.objects = ih.objects;
  st.pairs = ih.pairs;
  st.vision = vision;
  st.in_hand_per_batch = ih.in_hand_per_batch;
  st.mesh_per_batch = ih.mesh_per_batch;
  st.mesh_occlusion = ih.mesh_occlusion;
  st.seed = cfg.seed;
  learn::AugmentConfig augment;
  auto source = std::make_unique<InHandPairSource>(st, mesh_objects, learn::OcclusionConfig{},
                                                   augment);
  const std::int64_t steps = source->steps_per_epoch();

  // Held-out states: another seed than every training epoch's.
  InHandPairsConfig held = ih.pairs;
  held.states = ih.eval_states;
  held.seed = ih.pairs.seed ^ 0x4e1d07ULL;
  std::vector<InHandPairs> heldout;
  for (const std::string& o : ih.objects)
    heldout.push_back(sample_in_hand_pairs(o, held, vision, "config.in_hand"));
  auto evaluate = [&](const std::string& when, std::int64_t step) {
    json out = json::object();
    for (std::size_t k = 0; k < ih.objects.size(); ++k) {
      const InHandPairs& p = heldout[k];
      const auto r = eval::in_hand_resolution(model, p.current, p.current2, p.goal, p.goal_same,
                                              p.angle);
      out[ih.objects[k]] = r.to_json();
      const std::string m = "heldout_" + ih.objects[k] + "_";
      ctx.metric(step, m + "auc", r.auc);
      ctx.metric(step, m + "spearman_small", r.spearman_small);
      ctx.metric(step, m + "pearson", r.pearson);
      ctx.metric(step, m + "zero_angle_gap", r.zero_gap);
      ctx.metric(step, m + "self_noise", r.self_noise);
      char line[300];
      std::snprintf(line, sizeof line,
                    "held-out in-hand %s (%s): pearson %.3f, spearman d_R<=0.5 %.3f, AUC %.3f, "
                    "latent at 0.1 rad %.3f, self-noise %.3f, gap at 0 %.3f",
                    ih.objects[k].c_str(), when.c_str(), r.pearson, r.spearman_small, r.auc,
                    r.latent_at_0_1, r.self_noise, r.zero_gap);
      ctx.log(line);
    }
    return out;
  };
  ctx.progress(0.0, "evaluating before fine-tuning");
  const json before = evaluate("before", 0);

  learn::EncoderTrainConfig tc;
  tc.encoder = arch;
  tc.epochs = cfg.epochs;
  tc.batch_size = ih.in_hand_per_batch + ih.mesh_per_batch;
  tc.optimizer.lr = cfg.lr;
  tc.optimizer.weight_decay = 0;
  tc.optimizer.warmup_epochs = static_cast<double>(cfg.warmup_steps) / steps;
  tc.optimizer.min_lr = 0;
  tc.seed = cfg.seed;
  tc.threads = cfg.threads;
  tc.log_every_steps = 1;
  learn::EncoderTrainer trainer(tc, model, std::move(source));
  if (!trainer.train(ctx)) return;  // stopped: the checkpoint is written, the job ends cancelled
  const json after = evaluate("after", trainer.global_step());
  learn::save_checkpoint(ctx.artifacts_dir() / "encoder.pt", *model, nullptr,
                         json{{"format", "reorient.encoder/1"},
                              {"encoder", config::to_json(arch)},
                              {"finetuned_from", cfg.checkpoint},
                              {"objects", objects},
                              {"source", "in_hand"}});
  ctx.artifact("encoder.pt");
  ctx.summary({{"source", "in_hand"},
               {"steps", trainer.global_step()},
               {"in_hand_before", before},
               {"in_hand_after", after}});
}

}  // namespace

void run_encoder_finetune(const EncoderFinetuneConfig& cfg, RunContext& ctx) {
  nn::set_torch_threads(cfg.threads);
  nn::PointNet2Encoder model = learn::load_encoder(cfg.checkpoint);
  if (cfg.source == FinetuneSource::kInHand) return finetune_in_hand(cfg, model, ctx);
  const nn::EncoderConfig arch = model->config();
  learn::RenderedPairs::Settings ps;
  ps.num_points = arch.num_points;
  ps.pairs_per_epoch = cfg.pairs_per_epoch;
  ps.batch_pairs = cfg.batch_pairs;
  ps.holdout_fraction = cfg.holdout_fraction;
  ps.eval_pairs = cfg.eval_pairs;
  ps.seed = cfg.seed;
  RenderedDataset dataset = read_rendered_dataset(cfg.dataset);
  // The objects the encoder knows: its base's and the dataset's.
  json objects = learn::read_checkpoint_meta(cfg.checkpoint).value("objects", json::array());
  for (const std::string& o : dataset.objects)
    if (std::find(objects.begin(), objects.end(), o) == objects.end()) objects.push_back(o);
  auto pairs = std::make_unique<learn::RenderedPairs>(std::move(dataset), ps);
  learn::RenderedPairs& data = *pairs;
  if (data.skipped())
    ctx.log("skipped " + std::to_string(data.skipped()) + " samples with no visible point");

  // The trainer's loop on rendered pairs: Adam without weight decay, warm-up over
  // cfg.warmup_steps steps then cosine to 0, a loss point per step.
  learn::EncoderTrainConfig tc;
  tc.encoder = arch;
  tc.epochs = cfg.epochs;
  tc.batch_size = cfg.batch_pairs;
  tc.optimizer.lr = cfg.lr;
  tc.optimizer.weight_decay = 0;
  tc.optimizer.warmup_epochs = static_cast<double>(cfg.warmup_steps) / data.steps_per_epoch();
  tc.optimizer.min_lr = 0;
  tc.seed = cfg.seed;
  tc.threads = cfg.threads;
  tc.log_every_steps = 1;
  ctx.progress(0.0, "evaluating before fine-tuning");
  const double before = data.heldout_pearson(model);
  ctx.metric(0, "heldout_pearson", before);
  ctx.log("held-out rendered pairs: pearson before = " + std::to_string(before));
  learn::EncoderTrainer trainer(tc, model, std::move(pairs));
  if (!trainer.train(ctx)) return;  // stopped: the checkpoint is written, the job ends cancelled

  const double after = data.heldout_pearson(model);
  ctx.metric(trainer.global_step(), "heldout_pearson", after);
  learn::save_checkpoint(ctx.artifacts_dir() / "encoder.pt", *model, nullptr,
                         json{{"format", "reorient.encoder/1"},
                              {"encoder", config::to_json(arch)},
                              {"finetuned_from", cfg.checkpoint},
                              {"objects", objects},
                              {"dataset", cfg.dataset}});
  ctx.artifact("encoder.pt");
  json summary = json::object();
  summary["heldout_pairs"] = data.heldout_pairs();
  summary["pearson_before"] = before;
  summary["pearson_after"] = after;
  summary["steps"] = trainer.global_step();
  ctx.summary(summary);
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
  r->add<EncoderFinetuneConfig>(
      "encoder.finetune",
      "Fine-tune an encoder on rendered clouds or in-hand pairs; held-out figures before/after",
      run_encoder_finetune);
}

}  // namespace reorient
