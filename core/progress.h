// A progress bar on stderr: fraction done, elapsed and remaining time. Thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace caustic {

class Progress {
 public:
  /// `total` work units; `quiet` suppresses all output.
  Progress(std::string label, double total, bool quiet = false);
  ~Progress();
  void add(double units);
  /// For time-budgeted work: the fraction of the budget spent replaces the unit count.
  void set_fraction(double fraction);
  void finish();
  double elapsed_seconds() const;
  /// Replaces the label (e.g. a count of finished jobs), shown from the next redraw on.
  void set_label(std::string label);

 private:
  void draw(double fraction, bool final);
  std::string label_;
  double total_;
  bool quiet_, finished_ = false;
  int last_decile_ = -1;  // non-terminal output: one line per 10%
  std::atomic<double> done_{0};
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mutex_;
};

}  // namespace caustic
