#include "engine/learn/checkpoint.h"

#include <torch/serialize.h>

#include <minizip/unzip.h>
#include <unistd.h>

#include <vector>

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
  bool found = false;
  try {
    found = archive.try_read("meta", v);
  } catch (const std::exception&) {  // libtorch throws c10::Error and torch::jit::ErrorReport
    throw RunError("cannot read checkpoint " + path.string() + ": its header is corrupt");
  }
  if (!found || !v.isString())
    throw RunError("checkpoint " + path.string() + " has no reorient header (not a reorient checkpoint?)");
  json meta = json::parse(v.toStringRef(), nullptr, /*allow_exceptions=*/false);
  if (!meta.is_object())
    throw RunError("checkpoint " + path.string() + " has a damaged reorient header (not a JSON object)");
  return meta;
}

/// libtorch 1.13's archive reader trusts the bytes it reads: a damaged record can make it crash
/// (a SEGV in its TorchScript type parser) or allocate gigabytes (fuzz/fuzz_checkpoint.cpp found
/// both). So the zip is checked first, with minizip: every record stored or deflated as
/// libtorch writes them, their sizes bounded by the file's, each one's CRC-32 right.
void verify_archive(const std::filesystem::path& path) {
  const std::string where = "cannot read checkpoint " + path.string() + ": ";
  std::error_code ec;
  const std::uint64_t file_size = std::filesystem::file_size(path, ec);
  if (ec) throw RunError(where + ec.message());
  unzFile z = unzOpen64(path.c_str());
  if (!z) throw RunError(where + "not a zip archive (corrupt or not a checkpoint)");
  struct Closer {
    unzFile z;
    ~Closer() { unzClose(z); }
  } closer{z};
  std::vector<char> buf(1 << 16);
  std::uint64_t total = 0;
  int r = unzGoToFirstFile(z);
  if (r != UNZ_OK) throw RunError(where + "an empty or damaged zip archive");
  for (; r == UNZ_OK; r = unzGoToNextFile(z)) {
    unz_file_info64 info;
    char name[512];
    if (unzGetCurrentFileInfo64(z, &info, name, sizeof name, nullptr, 0, nullptr, 0) != UNZ_OK)
      throw RunError(where + "a damaged zip directory");
    const std::string record = std::string("record ") + name;
    // libtorch stores its tensor records whole and deflates its small code records.
    const bool stored = info.compression_method == 0, deflated = info.compression_method == 8;
    if (!stored && !deflated)
      throw RunError(where + record + " uses zip method " + std::to_string(info.compression_method) +
                     " (libtorch writes 0 or 8): not a checkpoint");
    if (stored && info.compressed_size != info.uncompressed_size)
      throw RunError(where + record + " is damaged (its sizes disagree)");
    total += info.uncompressed_size;
    if (info.compressed_size > file_size || total > 4 * file_size + (16u << 20))
      throw RunError(where + record + " claims more bytes than the file can hold");
    if (unzOpenCurrentFile(z) != UNZ_OK) throw RunError(where + record + " is damaged");
    std::uint64_t got = 0;
    int n;
    while ((n = unzReadCurrentFile(z, buf.data(), static_cast<unsigned>(buf.size()))) > 0) got += n;
    const int closed = unzCloseCurrentFile(z);  // UNZ_CRCERROR when the bytes do not match
    if (n < 0 || got != info.uncompressed_size || closed != UNZ_OK)
      throw RunError(where + record + (closed == UNZ_CRCERROR ? " fails its CRC-32 check" : " is damaged"));
  }
  if (r != UNZ_END_OF_LIST_OF_FILE) throw RunError(where + "a damaged zip directory");
}

void open(torch::serialize::InputArchive& archive, const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw RunError("checkpoint not found: " + path.string());
  verify_archive(path);
  try {
    archive.load_from(path.string());
  } catch (const std::exception&) {  // c10::Error, torch::jit::ErrorReport, ...
    throw RunError("cannot read checkpoint " + path.string() + ": corrupt or not a checkpoint");
  }
}

/// The shape of each of the tensors Adam (or AdamW) keeps per parameter, as loaded: libtorch
/// does not compare them with the parameters, and a mismatch would surface at the next step.
void check_optimizer_state(torch::optim::Optimizer& optimizer, const std::filesystem::path& path) {
  for (const auto& group : optimizer.param_groups()) {
    for (const torch::Tensor& p : group.params()) {
      auto it = optimizer.state().find(c10::guts::to_string(p.unsafeGetTensorImpl()));
      if (it == optimizer.state().end()) continue;
      std::vector<torch::Tensor> kept;
      if (auto* a = dynamic_cast<torch::optim::AdamParamState*>(it->second.get()))
        kept = {a->exp_avg(), a->exp_avg_sq(), a->max_exp_avg_sq()};
      else if (auto* w = dynamic_cast<torch::optim::AdamWParamState*>(it->second.get()))
        kept = {w->exp_avg(), w->exp_avg_sq(), w->max_exp_avg_sq()};
      for (const torch::Tensor& t : kept) {
        if (!t.defined() || (t.sizes() == p.sizes() && t.scalar_type() == p.scalar_type()))
          continue;
        throw RunError("checkpoint " + path.string() +
                       ": the optimiser state does not match this model (a moment of shape " +
                       c10::str(t.sizes()) + " for a parameter of shape " + c10::str(p.sizes()) +
                       ")");
      }
    }
  }
}

}  // namespace

json read_checkpoint_meta(const std::filesystem::path& path) {
  torch::serialize::InputArchive archive;
  open(archive, path);
  return read_meta(archive, path);
}

json load_checkpoint(const std::filesystem::path& path, torch::nn::Module& module,
                     torch::optim::Optimizer* optimizer, bool* optimizer_loaded) {
  if (optimizer_loaded) *optimizer_loaded = false;
  torch::serialize::InputArchive archive;
  open(archive, path);
  const json meta = read_meta(archive, path);
  // libtorch's Module::load replaces each tensor with the stored one whatever its shape: note
  // the model's shapes and types first, so a checkpoint of another architecture is refused here
  // rather than failing (or worse) at the first forward pass. Empty buffers take any shape.
  struct Slot {
    std::vector<std::int64_t> sizes;
    c10::ScalarType dtype;
    bool buffer;
  };
  std::vector<Slot> slots;
  for (const auto& p : module.named_parameters(/*recurse=*/true))
    slots.push_back({p.value().sizes().vec(), p.value().scalar_type(), false});
  for (const auto& b : module.named_buffers(/*recurse=*/true))
    slots.push_back({b.value().sizes().vec(), b.value().scalar_type(), true});
  try {
    torch::serialize::InputArchive model_archive;
    archive.read("model", model_archive);
    module.load(model_archive);
    std::size_t i = 0;
    auto check = [&](const std::string& name, const torch::Tensor& t) {
      const Slot& s = slots[i++];
      // A buffer that starts empty takes its size from the file (the runner's saved RNG state).
      const bool sized_by_file = s.buffer && c10::multiply_integers(s.sizes) == 0;
      if ((sized_by_file || t.sizes().vec() == s.sizes) && t.scalar_type() == s.dtype) return;
      throw RunError("checkpoint " + path.string() + " does not match this model: " + name +
                     " is " + c10::toString(t.scalar_type()) + " " + c10::str(t.sizes()) +
                     " in the file, " + c10::toString(s.dtype) + " " + c10::str(c10::IntArrayRef(s.sizes)) +
                     " in the model (different architecture?)");
    };
    for (const auto& p : module.named_parameters(/*recurse=*/true)) check(p.key(), p.value());
    for (const auto& b : module.named_buffers(/*recurse=*/true)) check(b.key(), b.value());
    if (optimizer) {
      torch::serialize::InputArchive opt_archive;
      if (archive.try_read("optimizer", opt_archive)) {
        optimizer->load(opt_archive);
        check_optimizer_state(*optimizer, path);
        if (optimizer_loaded) *optimizer_loaded = true;
      } else if (!optimizer_loaded) {
        throw RunError("checkpoint " + path.string() + " has no optimiser state to resume from");
      }
    }
  } catch (const RunError&) {
    throw;
  } catch (const c10::Error& e) {
    throw RunError("checkpoint " + path.string() +
                   " does not match this model (different architecture?): " +
                   std::string(e.what_without_backtrace()));
  } catch (const std::exception& e) {  // e.g. torch::jit::ErrorReport from a damaged record
    throw RunError("checkpoint " + path.string() + " is damaged: " + e.what());
  }
  return meta;
}

void export_state_dict(const std::filesystem::path& path, const torch::nn::Module& module) {
  c10::Dict<std::string, at::Tensor> dict;
  for (const auto& p : module.named_parameters(/*recurse=*/true)) dict.insert(p.key(), p.value().detach().clone());
  for (const auto& b : module.named_buffers(/*recurse=*/true)) dict.insert(b.key(), b.value().detach().clone());
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  write_file_atomic(path, std::string_view(bytes.data(), bytes.size()));
}

}  // namespace reorient::learn
