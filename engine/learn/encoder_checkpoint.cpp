// load_encoder (engine/learn/checkpoint.h), apart from the checkpoint reader so that the reader
// builds without the encoder (fuzz/fuzz_checkpoint.cpp).
#include "engine/core/error.h"
#include "engine/learn/checkpoint.h"

namespace reorient::learn {

nn::PointNet2Encoder load_encoder(const std::filesystem::path& path) {
  const json meta = read_checkpoint_meta(path);
  if (!meta.contains("encoder"))
    throw RunError("checkpoint " + path.string() + " does not describe an encoder (no \"encoder\")");
  const auto arch = config::parse<nn::EncoderConfig>(meta["encoder"], "checkpoint.encoder");
  nn::PointNet2Encoder model(arch, "checkpoint.encoder");
  load_checkpoint(path, *model, nullptr);
  return model;
}

}  // namespace reorient::learn
