#include "core/stats.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace caustic {

void Stats::add(const std::string& key, double value, const std::string& unit,
                const std::string& label) {
  entries_.push_back({key, label.empty() ? key : label, unit, "", value, false, {}});
}

void Stats::add_text(const std::string& key, const std::string& value, const std::string& label) {
  entries_.push_back({key, label.empty() ? key : label, "", value, 0, true, {}});
}

void Stats::add_json(const std::string& key, nlohmann::json value, const std::string& summary,
                     const std::string& label) {
  entries_.push_back({key, label.empty() ? key : label, "", summary, 0, true, std::move(value)});
}

void Stats::add_seconds(const std::string& pass, double seconds) {
  for (auto& [name, s] : passes_)
    if (name == pass) {
      s += seconds;
      return;
    }
  passes_.emplace_back(pass, seconds);
}

double Stats::seconds(const std::string& pass) const {
  for (const auto& [name, s] : passes_)
    if (name == pass) return s;
  return 0;
}

double Stats::total_seconds() const {
  double total = 0;
  for (const auto& pass : passes_) total += pass.second;
  return total;
}

std::optional<double> Stats::value(const std::string& key) const {
  for (auto it = entries_.rbegin(); it != entries_.rend(); ++it)
    if (it->key == key && !it->is_text) return it->value;
  return std::nullopt;
}

std::optional<std::string> Stats::text(const std::string& key) const {
  for (auto it = entries_.rbegin(); it != entries_.rend(); ++it)
    if (it->key == key && it->is_text) return it->text;
  return std::nullopt;
}

void Stats::merge(const Stats& other) {
  entries_.insert(entries_.end(), other.entries_.begin(), other.entries_.end());
  for (const auto& [name, s] : other.passes_) add_seconds(name, s);
}

nlohmann::json Stats::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const Entry& e : entries_) {
    if (!e.json.is_null())
      j[e.key] = e.json;
    else if (e.is_text)
      j[e.key] = e.text;
    else
      j[e.key] = {{"value", e.value}, {"unit", e.unit}};
  }
  nlohmann::json p = nlohmann::json::object();
  for (const auto& [name, s] : passes_) p[name] = s;
  j["pass_seconds"] = p;
  return j;
}

void Stats::print(std::FILE* out) const {
  std::fprintf(out, "stats:\n");
  for (const Entry& e : entries_) {
    if (e.is_text)
      std::fprintf(out, "  %-26s %s\n", (e.label + ":").c_str(), e.text.c_str());
    else
      std::fprintf(out, "  %-26s %.6g %s\n", (e.label + ":").c_str(), e.value, e.unit.c_str());
  }
  for (const auto& [name, s] : passes_)
    std::fprintf(out, "  %-26s %.3f s\n", (name + " time:").c_str(), s);
}

void write_text_atomic(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  fs::path p(path);
  std::string name = ".";  // appended to: see temporary_name in core/image_io.cpp
  name += p.filename().string();
  name += ".partial-";
  name += std::to_string(getpid());
  fs::path tmp = p.parent_path() / name;
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw std::runtime_error(path + ": cannot open for writing");
    f << text;
    if (!f.flush()) throw std::runtime_error(path + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, p, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot move the finished file into place");
  }
}

void Stats::write_json(const std::string& path) const {
  write_text_atomic(path, to_json().dump(2) + "\n");
}

}  // namespace caustic
