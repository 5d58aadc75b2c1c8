#include "app/cli.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace caustic::cli {

namespace {

/// A flag ("-o", "--spp", "--spp=4"), not a value: "-2" and "-.5" are negative numbers.
bool is_flag_word(const std::string& a) {
  return a.size() > 1 && a[0] == '-' &&
         !(std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.');
}

/// A flag as written: its name and, for "--name=value", the value after the first '='.
struct FlagWord {
  std::string name;
  std::optional<std::string> value;
};

FlagWord split_flag_word(const std::string& a) {
  if (auto eq = a.find('='); eq != std::string::npos && a.rfind("--", 0) == 0)
    return {a.substr(0, eq), a.substr(eq + 1)};
  return {a, std::nullopt};
}

/// The spec whose long or short name is `name` (the last one, should two share it).
const FlagSpec& find_spec(const std::vector<FlagSpec>& specs, const std::string& name) {
  const FlagSpec* spec = nullptr;
  for (const FlagSpec& s : specs)
    if (s.name == name || (!s.short_name.empty() && s.short_name == name)) spec = &s;
  if (!spec) throw UsageError("unknown flag '" + name + "' (see --help)");
  return *spec;
}

/// A flag's value: "1" for a switch, else its inline value or the next argument (`next`,
/// nullptr at the end of the command line; uses_next says it was taken).
struct FlagValue {
  std::string text;
  bool uses_next = false;
};

FlagValue flag_value(const FlagSpec& spec, const FlagWord& word, const std::string* next) {
  if (spec.value_name.empty()) {
    if (word.value) throw UsageError(spec.name + " takes no value");
    return {std::string(1, '1')};  // (not "1": g++ 12 warns falsely, -Wrestrict)
  }
  if (word.value) return {*word.value};
  if (!next) throw UsageError(spec.name + " needs a value (" + spec.value_name + ")");
  return {*next, true};
}

}  // namespace

Args::Args(const std::vector<FlagSpec>& specs, const std::vector<std::string>& argv,
           size_t max_positionals) {
  for (size_t i = 0; i < argv.size(); ++i) {
    if (!is_flag_word(argv[i])) {
      positionals_.push_back(argv[i]);
      continue;
    }
    const FlagWord word = split_flag_word(argv[i]);
    const FlagSpec& spec = find_spec(specs, word.name);
    FlagValue value = flag_value(spec, word, i + 1 < argv.size() ? &argv[i + 1] : nullptr);
    values_[spec.name] = std::move(value.text);
    if (value.uses_next) ++i;
  }
  if (positionals_.size() > max_positionals)
    throw UsageError("unexpected argument '" + positionals_[max_positionals] + "'");
}

std::optional<std::string> Args::get(const std::string& flag) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

long long Args::integer(const std::string& flag, long long fallback, long long lo,
                        long long hi) const {
  auto v = get(flag);
  if (!v) return fallback;
  errno = 0;
  char* end = nullptr;
  long long x = std::strtoll(v->c_str(), &end, 10);
  if (v->empty() || *end != 0 || errno == ERANGE || x < lo || x > hi)
    throw UsageError(flag + ": expected an integer in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got '" + *v + "'");
  return x;
}

unsigned long long Args::unsigned_integer(const std::string& flag,
                                          unsigned long long fallback) const {
  auto v = get(flag);
  if (!v) return fallback;
  errno = 0;
  char* end = nullptr;
  if (v->empty() || (*v)[0] == '-')
    throw UsageError(flag + ": expected a non-negative integer, got '" + *v + "'");
  unsigned long long x = std::strtoull(v->c_str(), &end, 10);
  if (*end != 0 || errno == ERANGE)
    throw UsageError(flag + ": expected a non-negative integer, got '" + *v + "'");
  return x;
}

double Args::real(const std::string& flag, double fallback, double lo, double hi) const {
  auto v = get(flag);
  if (!v) return fallback;
  char* end = nullptr;
  double x = std::strtod(v->c_str(), &end);
  if (v->empty() || *end != 0 || !std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream s;
    s << flag << ": expected a number in [" << lo << ", " << hi << "], got '" << *v << "'";
    throw UsageError(s.str());
  }
  return x;
}

std::string Args::text(const std::string& flag, const std::string& fallback) const {
  auto v = get(flag);
  if (!v) return fallback;
  if (v->empty()) throw UsageError(flag + ": empty value");
  return *v;
}

std::string format_help(const std::string& usage, const std::string& summary,
                        const std::vector<FlagSpec>& specs) {
  std::ostringstream s;
  s << "usage: " << usage << "\n\n" << summary << "\n\noptions:\n";
  for (const FlagSpec& f : specs) {
    std::string left = "  " + (f.short_name.empty() ? "" : f.short_name + ", ") + f.name;
    if (!f.value_name.empty()) left += " " + f.value_name;
    s << left;
    if (left.size() < 26)
      s << std::string(26 - left.size(), ' ');
    else
      s << "\n" << std::string(26, ' ');
    s << f.help << "\n";
  }
  return s.str();
}

}  // namespace caustic::cli
