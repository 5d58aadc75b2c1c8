// The one rule for how many passes a progressive method (pm's photon passes, sppm) runs: a set
// number, or under a time budget as many as fit, the time of the last pass predicting the next.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "core/progress.h"
#include "core/stats.h"

namespace caustic {

/// What run_passes ran: the number of passes and the wall time of the last one (seconds).
struct PassCount {
  uint64_t passes = 0;
  double last_pass_seconds = 0;
};

/// Runs run_pass(1), run_pass(2), ... with progress on stderr (`label`, silent when `quiet`).
/// Untimed (time_budget <= 0): `passes` passes, or `default_passes` when `passes` is 0. Timed:
/// at least one pass, then another while the budget left on `timer` (which started with the
/// render, so that set-up counts) is at least the last pass's time, and at most `passes` when
/// it is set. run_pass(uint64_t pass) is called with the 1-based pass index.
template <class RunPass>
PassCount run_passes(const std::string& label, uint64_t passes, uint64_t default_passes,
                     double time_budget, const Timer& timer, bool quiet, RunPass&& run_pass) {
  const bool timed = time_budget > 0;
  const uint64_t max_passes =
      passes > 0 ? passes : (timed ? std::numeric_limits<uint64_t>::max() : default_passes);
  Progress progress(label, timed ? time_budget : static_cast<double>(max_passes), quiet);
  PassCount run;
  for (;;) {
    Timer pass_timer;
    ++run.passes;
    run_pass(run.passes);
    run.last_pass_seconds = pass_timer.seconds();
    if (run.passes >= max_passes) break;
    if (timed) {
      progress.set_fraction(timer.seconds() / time_budget);
      if (time_budget - timer.seconds() < run.last_pass_seconds) break;
    } else {
      progress.add(1);
    }
  }
  progress.finish();
  return run;
}

}  // namespace caustic
