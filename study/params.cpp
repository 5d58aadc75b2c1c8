#include "study/params.h"

#include <cmath>
#include <stdexcept>
#include <tuple>

namespace caustic::study {

namespace {

using std::invalid_argument;

bool is_pm(Method m) { return uses_photon_maps(m); }

/// A count ("40000", "40k", "1.5M": passes/options.h's parse_count) in [lo, hi], with the
/// parameter's name in the error.
uint64_t parse_count(const std::string& name, const std::string& v, double lo, double hi) {
  try {
    return caustic::parse_count(v, static_cast<uint64_t>(lo), static_cast<uint64_t>(hi));
  } catch (const invalid_argument& e) {
    throw invalid_argument(name + ": " + e.what());
  }
}

double parse_real(const std::string& name, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != 0 || !std::isfinite(x) || x < lo || x > hi)
    throw invalid_argument(name + ": expected a number in [" + std::to_string(lo) + ", " +
                           std::to_string(hi) + "], got '" + v + "'");
  return x;
}

void need(bool ok, const std::string& name, const std::string& methods, Method m) {
  if (!ok)
    throw invalid_argument("parameter " + name + " applies to " + methods + " only, not to " +
                           std::string(method_name(m)));
}

/// The parameters of vcm, mlt and distribution; false when `name` is none of them.
bool apply_solver_param(RenderOptions& o, const std::string& name, const std::string& value) {
  const Method m = o.method;
  if (name == "vcm-mode") {
    need(m == Method::Vcm, name, "vcm", m);
    o.vcm.mode = parse_vcm_mode(value);
  } else if (name == "merge-radius") {
    need(m == Method::Vcm, name, "vcm", m);
    o.vcm.radius = static_cast<float>(parse_real(name, value, 1e-9, 1e9));
  } else if (name == "large-step-probability") {
    need(m == Method::Mlt, name, "mlt", m);
    o.mlt.large_step_probability = static_cast<float>(parse_real(name, value, 0, 1));
  } else if (name == "mutation-sigma") {
    need(m == Method::Mlt, name, "mlt", m);
    o.mlt.mutation_sigma = static_cast<float>(parse_real(name, value, 1e-6, 1 - 1e-6));
  } else if (name == "chains") {
    need(m == Method::Mlt, name, "mlt", m);
    o.mlt.chains = static_cast<uint32_t>(parse_count(name, value, 1, 1 << 24));
  } else if (name == "bootstrap") {
    need(m == Method::Mlt, name, "mlt", m);
    o.mlt.bootstrap = static_cast<uint32_t>(parse_count(name, value, 1, 1 << 28));
  } else if (name == "branching") {
    need(m == Method::Distribution, name, "distribution", m);
    o.distribution.branching = static_cast<uint32_t>(parse_count(name, value, 1, 1024));
  } else {
    return false;
  }
  return true;
}

}  // namespace

const std::vector<std::string>& param_names() {
  static const std::vector<std::string> names = {"photons",
                                                 "caustic-photons",
                                                 "k",
                                                 "gather-rays",
                                                 "cache-accuracy",
                                                 "irradiance-cache",
                                                 "sampler",
                                                 "termination",
                                                 "strategy",
                                                 "fractional-threshold",
                                                 "rr-depth",
                                                 "max-depth",
                                                 "passes",
                                                 "alpha",
                                                 "vcm-mode",
                                                 "merge-radius",
                                                 "large-step-probability",
                                                 "mutation-sigma",
                                                 "chains",
                                                 "bootstrap",
                                                 "branching"};
  return names;
}

void apply_param(RenderOptions& o, const std::string& name, const std::string& value) {
  const Method m = o.method;
  PhotonMappingOptions& pm = o.pm;
  if (name == "photons") {
    need(is_pm(m), name, "pm, pm-direct and lightmap", m);
    pm.global_photons = parse_count(name, value, 1, double(kMaxPhotons));
  } else if (name == "caustic-photons") {
    need(is_pm(m), name, "pm, pm-direct and lightmap", m);
    pm.caustic_photons = parse_count(name, value, 0, double(kMaxPhotons));
  } else if (name == "k") {
    need(is_pm(m), name, "pm, pm-direct and lightmap", m);
    pm.k = static_cast<uint32_t>(parse_count(name, value, 1, 100000));
  } else if (name == "gather-rays") {
    need(m == Method::Pm, name, "pm", m);
    try {
      std::tie(pm.gather_theta, pm.gather_phi) = parse_gather_rays(value);
    } catch (const invalid_argument& e) {
      throw invalid_argument(name + ": " + e.what());
    }
  } else if (name == "cache-accuracy") {
    need(m == Method::Pm, name, "pm", m);
    pm.cache.accuracy = static_cast<float>(parse_real(name, value, 1e-3, 10));
  } else if (name == "irradiance-cache") {
    need(m == Method::Pm, name, "pm", m);
    if (value != "on" && value != "off")
      throw invalid_argument(name + ": expected on or off, got '" + value + "'");
    pm.irradiance_cache = value == "on";
  } else if (name == "sampler") {
    o.sampler = parse_sampler_kind(value);
  } else if (name == "termination") {
    need(m == Method::Path, name, "path", m);
    o.termination = parse_termination(value);
  } else if (name == "strategy") {
    need(m == Method::Path, name, "path", m);
    o.strategy = parse_strategy(value);
  } else if (name == "fractional-threshold") {
    need(m == Method::Path, name, "path", m);
    o.termination = Termination::Fractional;
    o.fractional_threshold = static_cast<float>(parse_real(name, value, 1e-9, 1 - 1e-6));
  } else if (name == "passes") {
    need(renders_in_passes(m), name, "pm, pm-direct and sppm", m);
    o.passes = static_cast<uint32_t>(parse_count(name, value, 1, 1000000));
  } else if (name == "alpha") {
    need(renders_in_passes(m) || m == Method::Vcm, name, "pm, pm-direct, sppm and vcm", m);
    o.alpha = parse_real(name, value, 0, 1);
    if (!(o.alpha > 0))
      throw invalid_argument(name + ": expected a number in (0, 1], got '" + value + "'");
  } else if (name == "rr-depth") {
    o.rr_depth = static_cast<int>(parse_count(name, value, 1, kMaxPathDepth));
  } else if (name == "max-depth") {
    o.max_depth = value == "-1" ? kMaxPathDepth
                                : static_cast<int>(parse_count(name, value, 1, kMaxPathDepth));
  } else if (!apply_solver_param(o, name, value)) {
    std::string names;
    for (const std::string& n : param_names()) names += (names.empty() ? "" : ", ") + n;
    throw invalid_argument("unknown parameter '" + name + "' (expected " + names + ")");
  }
  if (is_pm(m)) pm.validate();
}

std::vector<Variant> make_variants(const std::vector<Method>& methods, const RenderOptions& base,
                                   const std::string& param,
                                   const std::vector<std::string>& values) {
  if (methods.empty()) throw invalid_argument("no methods to study");
  std::vector<Variant> out;
  for (Method m : methods) {
    RenderOptions o = base;
    o.method = m;
    const std::string method(method_name(m));
    if (param.empty()) {
      out.push_back({method, "", "", o, {}});
      continue;
    }
    for (const std::string& v : values) {
      RenderOptions ov = o;
      apply_param(ov, param, v);
      Variant variant{method + " " + param + "=" + v, param, v, ov, {}};
      // The plan decides the cache from its mode; the swept value is an explicit one.
      if (param == "irradiance-cache")
        variant.maps.irradiance_cache = v == "on" ? Mode::On : Mode::Off;
      out.push_back(variant);
    }
  }
  for (size_t i = 0; i < out.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (out[i].label == out[j].label)
        throw invalid_argument("'" + out[i].label + "' is listed twice");
  return out;
}

std::vector<std::string> split_list(const std::string& list) {
  std::vector<std::string> items;
  size_t start = 0;
  for (;;) {
    size_t end = list.find(',', start);
    std::string item =
        list.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (item.empty()) throw invalid_argument("empty item in list '" + list + "'");
    items.push_back(item);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return items;
}

}  // namespace caustic::study
