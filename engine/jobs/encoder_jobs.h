// Job kinds of the encoder: `encoder.train` (metric training + final evaluation) and
// `encoder.eval` (evaluation of a checkpoint).
#pragma once

#include "engine/eval/encoder_eval.h"
#include "engine/learn/encoder_trainer.h"

namespace reorient {

class JobRegistry;

struct TrainEvalConfig {
  eval::EncoderEvalSettings final_eval;
  int every_epochs = 5;
  int quick_pairs_per_object = 48;
  bool compare_untrained = true;

  template <class V>
  void visit(V& v) {
    final_eval.visit(v);
    v("every_epochs", every_epochs, "quick evaluation every N epochs (0 = only at the end)",
      Rule().ge(0));
    v("quick_pairs_per_object", quick_pairs_per_object,
      "pairs per object and level of the quick evaluations", Rule().ge(2));
    v("compare_untrained", compare_untrained,
      "also evaluate the untrained encoder (same seed) for reference");
  }
};

struct EncoderTrainJobConfig {
  learn::EncoderTrainConfig train;
  TrainEvalConfig eval;

  template <class V>
  void visit(V& v) {
    train.visit(v);
    v("eval", eval, "evaluation during and after training");
  }
  void validate(const std::string& path) const { train.validate(path); }
};

struct EncoderEvalJobConfig {
  std::string checkpoint;
  std::vector<std::string> objects = {"peach", "pear", "rubiks_cube", "tuna_can"};
  std::vector<std::string> mesh_paths;
  learn::OcclusionConfig occlusion;
  learn::AugmentConfig augment;
  eval::EncoderEvalSettings settings;
  int threads = 0;

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint, "encoder checkpoint (.pt written by encoder.train)",
      Rule().non_empty());
    v("objects", objects, "library objects", Rule().one_of(object_names()));
    v("mesh_paths", mesh_paths, "real meshes (OBJ) evaluated too");
    v("occlusion", occlusion, "how clouds are occluded");
    v("augment", augment, "jitter and shuffling");
    settings.visit(v);
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
  }
  void validate(const std::string& path) const;
};

void run_encoder_train(const EncoderTrainJobConfig& config, RunContext& ctx);
void run_encoder_eval(const EncoderEvalJobConfig& config, RunContext& ctx);

void register_encoder_kinds(JobRegistry* registry);

}  // namespace reorient
