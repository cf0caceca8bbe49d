// Which files a job submitted to the server may name. A config field that names a file is
// declared once, in its struct's visit (Rule().path()), so the schema marks it; at submission
// every such field of the resolved config must lie under one of the server's allowed roots (its
// data directory, its configs/ and models/ folders, and every --allow-path DIR), after `..` and
// symlinks are resolved. Without this, whoever may submit a job could make the server open any
// file it can read (a job runs as the server's user) and learn about it from the error.
// `reorient run` on the command line is not guarded: its user is the operator.
//
// Relative paths are taken against the server's working directory, as its job processes do.
// What is checked is the path as it resolves at submission; a root's content is the operator's.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/config.h"

namespace reorient::api {

class PathGuard {
 public:
  /// Roots that do not exist are kept by their absolute name (a root may appear later, such
  /// as a data directory made at start-up); empty entries are skipped.
  explicit PathGuard(const std::vector<std::filesystem::path>& roots);

  /// Whether `p` (relative to the working directory) resolves inside a root.
  bool allowed(const std::filesystem::path& p) const;
  /// Throws ApiError(403) naming every path field of `config` (described by `schema`) that lies
  /// outside the roots, with the roots; the error's field is the first of them.
  void check(const json& schema, const json& config) const;

  const std::vector<std::filesystem::path>& roots() const { return roots_; }

 private:
  std::vector<std::filesystem::path> roots_;  // absolute, symlinks resolved
};

}  // namespace reorient::api
