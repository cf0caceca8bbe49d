#include "engine/jobs/registry.h"

#include <stdexcept>

#include "engine/jobs/builtin.h"

namespace reorient {

json JobSpec::to_json() const {
  json j = json::object();
  j["kind"] = kind;
  if (!name.empty()) j["name"] = name;
  j["config"] = config;
  if (limits.any()) j["limits"] = config::to_json(limits);
  return j;
}

void JobRegistry::add_kind(JobKind kind) {
  if (kinds_.count(kind.name)) throw std::logic_error("job kind registered twice: " + kind.name);
  kinds_.emplace(kind.name, std::move(kind));
}

void JobRegistry::set_control(const std::string& name,
                              std::function<json(const json& body)> control) {
  auto it = kinds_.find(name);
  if (it == kinds_.end()) throw std::logic_error("set_control: no job kind " + name);
  it->second.control = std::move(control);
}

const JobKind* JobRegistry::find(const std::string& name) const {
  auto it = kinds_.find(name);
  return it == kinds_.end() ? nullptr : &it->second;
}

std::vector<std::string> JobRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [name, _] : kinds_) out.push_back(name);
  return out;
}

JobSpec JobRegistry::validate(const json& spec) const {
  if (!spec.is_object())
    throw ConfigError("", "a job spec must be a JSON object {\"kind\": ..., \"config\": {...}}, got " +
                              config::detail::type_name(spec));
  for (auto it = spec.begin(); it != spec.end(); ++it) {
    const auto& k = it.key();
    if (k != "kind" && k != "config" && k != "name" && k != "limits")
      throw ConfigError(k, "unknown key (valid keys: kind, config, name, limits)");
  }
  auto kit = spec.find("kind");
  if (kit == spec.end()) throw ConfigError("kind", "missing (one of: " + join(names()) + ")");
  if (!kit->is_string())
    throw ConfigError("kind", "expected string, got " + config::detail::type_name(*kit));
  const JobKind* kind = find(kit->get<std::string>());
  if (!kind)
    throw ConfigError("kind", "unknown kind \"" + kit->get<std::string>() + "\" (one of: " +
                                  join(names()) + ")");
  JobSpec out;
  out.kind = kind->name;
  if (auto nit = spec.find("name"); nit != spec.end()) {
    if (!nit->is_string())
      throw ConfigError("name", "expected string, got " + config::detail::type_name(*nit));
    out.name = nit->get<std::string>();
    if (out.name.size() > 200) throw ConfigError("name", "longer than 200 characters");
  }
  if (auto lit = spec.find("limits"); lit != spec.end() && !lit->is_null())
    out.limits = config::parse<JobLimits>(*lit, "limits");
  json cfg = json::object();
  if (auto cit = spec.find("config"); cit != spec.end() && !cit->is_null()) cfg = *cit;
  out.config = kind->resolve(cfg);
  return out;
}

json JobRegistry::describe() const {
  json out = json::array();
  for (const auto& [name, kind] : kinds_) {
    json k = json::object();
    k["kind"] = name;
    k["description"] = kind.description;
    k["schema"] = kind.schema();
    k["defaults"] = kind.defaults();
    out.push_back(k);
  }
  return out;
}

const JobRegistry& builtin_registry() {
  static const JobRegistry registry = [] {
    JobRegistry r;
    register_builtin_kinds(&r);
    return r;
  }();
  return registry;
}

}  // namespace reorient
