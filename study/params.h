// Study parameters: method settings a study can sweep (`--param NAME=V1,V2,...`).
#pragma once

#include <string>
#include <vector>

#include "study/study.h"

namespace caustic::study {

/// The parameter names, for help texts: photons, caustic-photons, k, gather-rays,
/// cache-accuracy, irradiance-cache, sampler, termination, fractional-threshold, strategy,
/// rr-depth, max-depth, passes, alpha, radiosity-solver, hierarchical, radiosity-refine,
/// lightmap-texels.
const std::vector<std::string>& param_names();

/// Sets `name` to `value` in `options`. Counts take k / M suffixes (10k = 10000). Throws
/// std::invalid_argument naming the parameter, for an unknown name, a bad value, or a
/// parameter that does not apply to options.method.
void apply_param(RenderOptions& options, const std::string& name, const std::string& value);

/// Variants for each method, crossed with each value of the parameter (none when param is
/// empty). `base` supplies every other setting. Throws std::invalid_argument.
std::vector<Variant> make_variants(const std::vector<Method>& methods, const RenderOptions& base,
                                   const std::string& param,
                                   const std::vector<std::string>& values);

/// Splits "a,b,c" (no empty items). Throws std::invalid_argument.
std::vector<std::string> split_list(const std::string& list);

}  // namespace caustic::study
