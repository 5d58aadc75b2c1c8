// Command-line parsing for the caustic command: flags into options, nothing else.
#pragma once

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace caustic::cli {

/// A usage error: printed as one line, exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct FlagSpec {
  std::string name;        // "--spp"
  std::string short_name;  // "-o" or empty
  std::string value_name;  // "N"; empty for boolean switches
  std::string help;        // includes default and unit
};

/// Parsed arguments of one subcommand: flags by long name, and positionals.
class Args {
 public:
  Args(const std::vector<FlagSpec>& specs, const std::vector<std::string>& argv,
       size_t max_positionals);
  bool has(const std::string& flag) const { return values_.count(flag) > 0; }
  std::optional<std::string> get(const std::string& flag) const;
  const std::vector<std::string>& positionals() const { return positionals_; }

  /// Typed accessors with range checks; they throw UsageError naming the flag.
  long long integer(const std::string& flag, long long fallback, long long lo, long long hi) const;
  unsigned long long unsigned_integer(const std::string& flag, unsigned long long fallback) const;
  double real(const std::string& flag, double fallback, double lo, double hi) const;
  std::string text(const std::string& flag, const std::string& fallback) const;
  bool flag(const std::string& flag) const { return has(flag); }

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positionals_;
};

std::string format_help(const std::string& usage, const std::string& summary,
                        const std::vector<FlagSpec>& specs);

}  // namespace caustic::cli
