#include "server/cli_args.h"

#include <algorithm>

namespace reorient::cli {

Args::Args(int argc, char** argv, int first, const std::vector<std::string>& valued,
           const std::vector<std::string>& switches) {
  auto is = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  for (int i = first; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      values_["help"].push_back("1");
      continue;
    }
    if (a.rfind("--", 0) != 0 || a == "--") {
      positionals_.push_back(a);
      continue;
    }
    std::string name = a.substr(2), value;
    bool inline_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    if (is(switches, name)) {
      if (inline_value) throw UsageError("--" + name + " takes no value");
      values_[name].push_back("1");
    } else if (is(valued, name)) {
      if (!inline_value) {
        if (i + 1 >= argc) throw UsageError("--" + name + " needs a value");
        value = argv[++i];
      }
      values_[name].push_back(value);
    } else {
      throw UsageError("unknown option --" + name);
    }
  }
}

std::string Args::get(const std::string& flag, const std::string& fallback) const {
  auto it = values_.find(flag);
  return it == values_.end() ? fallback : it->second.back();
}

std::vector<std::string> Args::all(const std::string& flag) const {
  auto it = values_.find(flag);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

int Args::get_int(const std::string& flag, int fallback, int min, int max) const {
  if (!has(flag)) return fallback;
  const std::string s = get(flag);
  try {
    std::size_t used = 0;
    const long v = std::stol(s, &used);
    if (used != s.size()) throw std::invalid_argument("");
    if (v < min || v > max)
      throw UsageError("--" + flag + " must be in [" + std::to_string(min) + ", " +
                       std::to_string(max) + "], got " + s);
    return static_cast<int>(v);
  } catch (const UsageError&) {
    throw;
  } catch (...) {
    throw UsageError("--" + flag + " expects an integer, got \"" + s + "\"");
  }
}

}  // namespace reorient::cli
