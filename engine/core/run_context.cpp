#include "engine/core/run_context.h"

#include "engine/core/fs.h"

namespace reorient {

void publish_image(RunContext& ctx, Snapshot::Kind kind, const std::string& relative_path,
                   std::string bytes, std::int64_t step, const std::string& mime) {
  const auto path = ctx.artifacts_dir() / relative_path;
  std::filesystem::create_directories(path.parent_path());
  write_file_atomic(path, bytes);
  ctx.artifact(relative_path);
  Snapshot snap;
  snap.kind = kind;
  snap.name = std::filesystem::path(relative_path).replace_extension().generic_string();
  snap.step = step;
  snap.mime = mime;
  snap.bytes = std::move(bytes);
  ctx.snapshot(snap);
}

}  // namespace reorient
