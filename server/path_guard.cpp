#include "server/path_guard.h"

#include <algorithm>
#include <system_error>

#include "server/problem.h"

namespace reorient::api {

namespace fs = std::filesystem;

namespace {

/// Absolute, lexically normal, symlinks resolved as far as the path exists.
fs::path resolve(const fs::path& p) {
  std::error_code ec;
  fs::path abs = fs::absolute(p, ec);
  if (ec) return {};
  fs::path r = fs::weakly_canonical(abs, ec);
  if (ec) return abs.lexically_normal();
  return r.lexically_normal();
}

bool inside(const fs::path& p, const fs::path& root) {
  auto pi = p.begin();
  for (auto ri = root.begin(); ri != root.end(); ++ri, ++pi) {
    if (ri->empty()) continue;  // a trailing separator
    if (pi == p.end() || *pi != *ri) return false;
  }
  return true;
}

}  // namespace

PathGuard::PathGuard(const std::vector<fs::path>& roots) {
  for (const auto& r : roots) {
    if (r.empty()) continue;
    const fs::path resolved = resolve(r);
    if (!resolved.empty() && std::find(roots_.begin(), roots_.end(), resolved) == roots_.end())
      roots_.push_back(resolved);
  }
}

bool PathGuard::allowed(const fs::path& p) const {
  const fs::path resolved = resolve(p);
  if (resolved.empty()) return false;
  return std::any_of(roots_.begin(), roots_.end(),
                     [&](const fs::path& root) { return inside(resolved, root); });
}

void PathGuard::check(const json& schema, const json& config) const {
  std::vector<std::string> refused;
  std::string first;
  for (const auto& f : config::path_fields(schema, config)) {
    if (allowed(f.value)) continue;
    if (first.empty()) first = f.field;
    refused.push_back(f.field + " = \"" + f.value.substr(0, 200) + "\"");
  }
  if (refused.empty()) return;
  std::string roots;
  for (const auto& r : roots_) roots += (roots.empty() ? "" : ", ") + r.string();
  throw ApiError(403,
                 join(refused, "; ") + (refused.size() == 1 ? " is" : " are") +
                     " outside the folders this server lets jobs open (" + roots +
                     "); move the file there or start the server with --allow-path DIR",
                 first);
}

}  // namespace reorient::api
