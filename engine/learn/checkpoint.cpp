#include "engine/learn/checkpoint.h"

#include <torch/serialize.h>

#include <unistd.h>

#include "engine/core/error.h"
#include "engine/core/fs.h"

namespace reorient::learn {
namespace {

std::filesystem::path temp_path(const std::filesystem::path& path) {
  return path.string() + ".tmp." + std::to_string(::getpid());
}

void publish(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  // save_to does not fsync; re-write through write_file_atomic's fsync+rename path.
  const std::string bytes = read_file(tmp);
  std::filesystem::remove(tmp);
  write_file_atomic(path, bytes);
}

}  // namespace

void save_checkpoint(const std::filesystem::path& path, const torch::nn::Module& module,
                     const torch::optim::Optimizer* optimizer, const json& meta) {
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model_archive;
  module.save(model_archive);
  archive.write("model", model_archive);
  if (optimizer) {
    torch::serialize::OutputArchive opt_archive;
    optimizer->save(opt_archive);
    archive.write("optimizer", opt_archive);
  }
  archive.write("meta", c10::IValue(meta.dump()));
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const auto tmp = temp_path(path);
  archive.save_to(tmp.string());
  publish(tmp, path);
}

namespace {

json read_meta(torch::serialize::InputArchive& archive, const std::filesystem::path& path) {
  c10::IValue v;
  if (!archive.try_read("meta", v) || !v.isString())
    throw RunError("checkpoint " + path.string() + " has no reorient header (not a reorient checkpoint?)");
  return json::parse(v.toStringRef());
}

void open(torch::serialize::InputArchive& archive, const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw RunError("checkpoint not found: " + path.string());
  try {
    archive.load_from(path.string());
  } catch (const c10::Error& e) {
    throw RunError("cannot read checkpoint " + path.string() + ": corrupt or not a checkpoint");
  }
}

}  // namespace

json read_checkpoint_meta(const std::filesystem::path& path) {
  torch::serialize::InputArchive archive;
  open(archive, path);
  return read_meta(archive, path);
}

json load_checkpoint(const std::filesystem::path& path, torch::nn::Module& module,
                     torch::optim::Optimizer* optimizer) {
  torch::serialize::InputArchive archive;
  open(archive, path);
  const json meta = read_meta(archive, path);
  try {
    torch::serialize::InputArchive model_archive;
    archive.read("model", model_archive);
    module.load(model_archive);
    if (optimizer) {
      torch::serialize::InputArchive opt_archive;
      if (!archive.try_read("optimizer", opt_archive))
        throw RunError("checkpoint " + path.string() + " has no optimiser state to resume from");
      optimizer->load(opt_archive);
    }
  } catch (const c10::Error& e) {
    throw RunError("checkpoint " + path.string() +
                   " does not match this model (different architecture?): " +
                   std::string(e.what_without_backtrace()));
  }
  return meta;
}

nn::PointNet2Encoder load_encoder(const std::filesystem::path& path) {
  const json meta = read_checkpoint_meta(path);
  if (!meta.contains("encoder"))
    throw RunError("checkpoint " + path.string() + " does not describe an encoder (no \"encoder\")");
  const auto arch = config::parse<nn::EncoderConfig>(meta["encoder"], "checkpoint.encoder");
  nn::PointNet2Encoder model(arch, "checkpoint.encoder");
  load_checkpoint(path, *model, nullptr);
  return model;
}

void export_state_dict(const std::filesystem::path& path, const torch::nn::Module& module) {
  c10::Dict<std::string, at::Tensor> dict;
  for (const auto& p : module.named_parameters(/*recurse=*/true)) dict.insert(p.key(), p.value().detach().clone());
  for (const auto& b : module.named_buffers(/*recurse=*/true)) dict.insert(b.key(), b.value().detach().clone());
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  write_file_atomic(path, std::string_view(bytes.data(), bytes.size()));
}

}  // namespace reorient::learn
