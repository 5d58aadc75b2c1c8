// How large each photon pass of progressive pm is under a time budget (docs/pm.md, "Pass
// size under --time"): the photon counts and samples per pixel the caller left at their
// defaults are replaced by smaller per-pass sizes, chosen by measurement, so that many passes
// fit in a budget of a few seconds; what the caller set stays as set.
#pragma once

#include <algorithm>
#include <cstdint>

#include "passes/options.h"

namespace caustic {

/// Per-pass sizes under a time budget: the defaults divided by kTimedPassDivisor for the
/// photon counts, and kTimedPassSpp samples per pixel (docs/pm.md has the measurements).
inline constexpr uint64_t kTimedPassDivisor = 10;
inline constexpr uint32_t kTimedPassSpp = 4;

/// One photon pass's size: stored photons per map and samples per pixel, and whether the
/// budget rule chose any of them (`sized`: false when all are as the caller set them).
struct PassSize {
  uint64_t global_photons = 0, caustic_photons = 0;
  uint32_t spp = 1;
  bool sized = false;
};

/// Whether progressive pm sizes its passes by the budget: pm or pm-direct under a time
/// budget, passes until it is spent (passes 0), not a pass range or loaded maps.
inline bool sizes_passes_by_budget(const RenderOptions& o) {
  return (o.method == Method::Pm || o.method == Method::PmDirect) && o.time_budget > 0 &&
         o.passes == 0 && o.pass_end == 0 && !o.pm.loaded_maps;
}

/// The size of every photon pass of a render: under sizes_passes_by_budget, each count or spp
/// flagged in `budget_sized` from the rule above (at least 1 photon where the map runs), the
/// others as given; otherwise all as given.
inline PassSize pass_size(const RenderOptions& o) {
  PassSize s{o.pm.global_photons, o.pm.caustic_photons, o.spp, false};
  if (!sizes_passes_by_budget(o)) return s;
  const auto smaller = [](uint64_t n) {
    return n == 0 ? 0 : std::max<uint64_t>(1, n / kTimedPassDivisor);
  };
  if (o.budget_sized.global_photons) s.global_photons = smaller(s.global_photons), s.sized = true;
  if (o.budget_sized.caustic_photons)
    s.caustic_photons = smaller(s.caustic_photons), s.sized = true;
  if (o.budget_sized.spp) s.spp = std::min(s.spp, kTimedPassSpp), s.sized = true;
  return s;
}

}  // namespace caustic
