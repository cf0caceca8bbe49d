#include "engine/core/episode.h"

namespace reorient {

json to_json(const FinishedEpisode& e) {
  return json{{"return", e.ret},
              {"length", e.length},
              {"successes", e.successes},
              {"success", e.success()},
              {"consecutive_successes", e.consecutive_successes},
              {"dropped", e.dropped},
              {"rot_dist", e.rot_dist},
              {"fault", e.fault}};
}

FinishedEpisode episode_from_json(const json& j, const std::string& path) {
  if (!j.is_object()) throw ConfigError(path, "expected an episode object");
  FinishedEpisode e;
  auto number = [&](const char* key, auto* out) {
    const auto it = j.find(key);
    if (it == j.end()) return;
    if (!it->is_number()) throw ConfigError(path + "." + key, "expected a number");
    *out = it->template get<std::decay_t<decltype(*out)>>();
  };
  auto flag = [&](const char* key, bool* out) {
    const auto it = j.find(key);
    if (it == j.end()) return;
    if (!it->is_boolean()) throw ConfigError(path + "." + key, "expected a boolean");
    *out = it->get<bool>();
  };
  number("return", &e.ret);
  number("length", &e.length);
  number("successes", &e.successes);
  if (!j.contains("successes") && j.contains("success")) {  // the point reach's older windows
    bool success = false;
    flag("success", &success);
    e.successes = success ? 1 : 0;
  }
  number("consecutive_successes", &e.consecutive_successes);
  number("rot_dist", &e.rot_dist);
  flag("dropped", &e.dropped);
  flag("fault", &e.fault);
  return e;
}

}  // namespace reorient
