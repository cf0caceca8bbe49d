// The three error tiers of reorient:
//  * internal invariants: REORIENT_CHECK aborts with file and line (a bug, not a user error);
//  * user input: ConfigError names the field path (`config.optimizer.lr`) and what is valid;
//  * runtime failures of a job (non-finite loss, unreadable file): RunError, the job fails cleanly.
#pragma once

#include <stdexcept>
#include <string>

namespace reorient {

/// Invalid user input. `field()` is the dotted path (`config.optimizer.lr`), `reason()` the
/// message without it; what() is "field: reason".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string field, const std::string& reason)
      : std::runtime_error(field.empty() ? reason : field + ": " + reason),
        field_(std::move(field)),
        reason_(reason) {}
  const std::string& field() const { return field_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string field_;
  std::string reason_;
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
