// The three error tiers of reorient:
//  * internal invariants: REORIENT_CHECK aborts with file and line (a bug, not a user error);
//  * user input: ConfigError names the field path (`config.optimizer.lr`) and what is valid;
//  * runtime failures of a job (non-finite loss, unreadable file): RunError, the job fails cleanly.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace reorient {

/// Invalid user input. `field()` is the dotted path (`config.optimizer.lr`), `reason()` the
/// message without it; what() is "field: reason". A config with several problems throws one
/// ConfigError listing them all (`problems()`, in field order; field() and reason() are the
/// first's; what() is "N problems: field: reason; field: reason; ...").
class ConfigError : public std::runtime_error {
 public:
  struct Problem {
    std::string field, reason;
  };
  ConfigError(std::string field, const std::string& reason)
      : std::runtime_error(field.empty() ? reason : field + ": " + reason),
        problems_{{std::move(field), reason}} {}
  /// `problems` must not be empty.
  explicit ConfigError(std::vector<Problem> problems)
      : std::runtime_error(describe(problems)), problems_(std::move(problems)) {}
  const std::string& field() const { return problems_.front().field; }
  const std::string& reason() const { return problems_.front().reason; }
  const std::vector<Problem>& problems() const { return problems_; }

 private:
  static std::string describe(const std::vector<Problem>& problems) {
    auto one = [](const Problem& p) { return p.field.empty() ? p.reason : p.field + ": " + p.reason; };
    if (problems.size() == 1) return one(problems.front());
    std::string out = std::to_string(problems.size()) + " problems: ";
    for (std::size_t i = 0; i < problems.size(); ++i) out += (i ? "; " : "") + one(problems[i]);
    return out;
  }
  std::vector<Problem> problems_;
};

/// A job that cannot go on (non-finite loss, missing input file, ...).
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

[[noreturn]] void check_failed(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace reorient

#define REORIENT_CHECK(cond, msg)                                                 \
  do {                                                                            \
    if (!(cond)) ::reorient::check_failed(#cond, __FILE__, __LINE__, (msg));      \
  } while (0)
