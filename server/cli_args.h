// A small argument parser for the `reorient` sub-commands: `--flag value`, `--flag=value`,
// repeated flags, boolean switches and positionals. Unknown flags are errors naming the flag.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace reorient::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Args {
 public:
  /// `valued`: flags that take a value; `switches`: flags that do not. "--help"/"-h" always
  /// parse as a switch named "help".
  Args(int argc, char** argv, int first, const std::vector<std::string>& valued,
       const std::vector<std::string>& switches);

  bool has(const std::string& flag) const { return values_.count(flag) > 0; }
  std::string get(const std::string& flag, const std::string& fallback = "") const;
  std::vector<std::string> all(const std::string& flag) const;
  int get_int(const std::string& flag, int fallback, int min, int max) const;
  const std::vector<std::string>& positionals() const { return positionals_; }

 private:
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positionals_;
};

}  // namespace reorient::cli
