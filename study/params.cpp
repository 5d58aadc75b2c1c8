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
                                                 "radiosity-solver",
                                                 "hierarchical",
                                                 "radiosity-refine",
                                                 "lightmap-texels"};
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
  } else if (name == "rr-depth") {
    o.rr_depth = static_cast<int>(parse_count(name, value, 1, kMaxPathDepth));
  } else if (name == "max-depth") {
    o.max_depth = value == "-1" ? kMaxPathDepth
                                : static_cast<int>(parse_count(name, value, 1, kMaxPathDepth));
  } else if (name == "radiosity-solver") {
    need(m == Method::Radiosity, name, "radiosity", m);
    o.radiosity.solver = radiosity::parse_solver(value);
  } else if (name == "hierarchical") {
    need(m == Method::Radiosity, name, "radiosity", m);
    if (value != "on" && value != "off")
      throw invalid_argument(name + ": expected on or off, got '" + value + "'");
    o.radiosity.hierarchical = value == "on";
  } else if (name == "radiosity-refine") {
    need(m == Method::Radiosity, name, "radiosity", m);
    o.radiosity.refine = parse_real(name, value, 1e-9, 0.5);
  } else if (name == "lightmap-texels") {
    need(m == Method::Radiosity || reads_lightmaps(m, pm.gather_source), name,
         "radiosity, lightmap and pm with --gather-source lightmap", m);
    const uint64_t texels = parse_count(name, value, 16, double(1ull << 28));
    if (m == Method::Radiosity) {
      o.radiosity.lightmap.atlas.texels_per_meter = 0;
      o.radiosity.lightmap.atlas.texel_budget = texels;
    } else {
      pm.lightmap.atlas.texels_per_meter = 0;
      pm.lightmap.atlas.texel_budget = texels;
    }
  } else {
    std::string names;
    for (const std::string& n : param_names()) names += (names.empty() ? "" : ", ") + n;
    throw invalid_argument("unknown parameter '" + name + "' (expected " + names + ")");
  }
  if (is_pm(m)) pm.validate();
  if (m == Method::Radiosity) o.radiosity.validate();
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
