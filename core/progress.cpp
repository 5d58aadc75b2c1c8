#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace caustic {

Progress::Progress(std::string label, double total, bool quiet)
    : label_(std::move(label)), total_(std::max(total, 1e-12)), quiet_(quiet) {
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { finish(); }

double Progress::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::set_label(std::string label) {
  std::lock_guard lock(mutex_);
  label_ = std::move(label);
}

void Progress::add(double units) {
  double prev = done_.load();
  while (!done_.compare_exchange_weak(prev, prev + units)) {
  }
  set_fraction((prev + units) / total_);
}

void Progress::set_fraction(double fraction) {
  if (quiet_) return;
  auto now = std::chrono::steady_clock::now();
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  if (now - last_draw_ < std::chrono::milliseconds(250)) return;
  last_draw_ = now;
  draw(fraction, false);
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (!quiet_) draw(1.0, true);
}

void Progress::draw(double fraction, bool final) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  double elapsed = elapsed_seconds();
  double left = fraction > 1e-6 ? elapsed * (1 - fraction) / fraction : 0.0;
  constexpr int kWidth = 30;
  int filled = static_cast<int>(fraction * kWidth);
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '=' : (i == filled ? '>' : ' ');
  bar[kWidth] = 0;
  bool tty = isatty(fileno(stderr));
  if (!tty && !final) {  // logs get a line per 10%, terminals a live bar
    int decile = static_cast<int>(fraction * 10);
    if (decile <= last_decile_) return;
    last_decile_ = decile;
  }
  std::fprintf(stderr, "%s%-14s [%s] %5.1f%%  %.1f s elapsed, %.1f s left%s", tty ? "\r" : "",
               label_.c_str(), bar, 100 * fraction, elapsed, final ? 0.0 : left,
               (final || !tty) ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace caustic
