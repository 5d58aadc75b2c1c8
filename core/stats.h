// Run statistics: named figures with units, printed on stderr and written as JSON.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace caustic {

class Stats {
 public:
  /// A figure shown as "label: value unit" and stored in JSON under key.
  void add(const std::string& key, double value, const std::string& unit,
           const std::string& label = "");
  void add_text(const std::string& key, const std::string& value, const std::string& label = "");
  /// Structured data (e.g. a per-iteration history) stored in JSON under key; stderr shows
  /// only `summary`.
  void add_json(const std::string& key, nlohmann::json value, const std::string& summary,
                const std::string& label = "");
  /// Seconds spent in a named pass (accumulates).
  void add_seconds(const std::string& pass, double seconds);
  double seconds(const std::string& pass) const;
  /// Seconds of all passes together.
  double total_seconds() const;
  /// The last figure or text stored under `key`, if any.
  std::optional<double> value(const std::string& key) const;
  std::optional<std::string> text(const std::string& key) const;
  /// Appends another run's figures and pass times (pass times of the same name add up).
  void merge(const Stats& other);

  nlohmann::json to_json() const;
  void print(std::FILE* out) const;
  /// Writes JSON atomically. Throws std::runtime_error.
  void write_json(const std::string& path) const;

 private:
  struct Entry {
    std::string key, label, unit, text;
    double value = 0;
    bool is_text = false;
    nlohmann::json json;  // add_json's (is_text too: text is its summary)
  };
  std::vector<Entry> entries_;
  std::vector<std::pair<std::string, double>> passes_;
};

/// Wall-clock stopwatch.
class Timer {
 public:
  Timer() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// Writes text to a file atomically (temporary file + rename). Throws std::runtime_error.
void write_text_atomic(const std::string& path, const std::string& text);

}  // namespace caustic
