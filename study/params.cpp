#include "study/params.h"

#include <algorithm>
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

bool pm_only(Method m) { return m == Method::Pm; }
bool path_only(Method m) { return m == Method::Path; }
bool vcm_only(Method m) { return m == Method::Vcm; }
bool mlt_only(Method m) { return m == Method::Mlt; }
bool distribution_only(Method m) { return m == Method::Distribution; }
bool passes_or_vcm(Method m) { return renders_in_passes(m) || m == Method::Vcm; }

bool radiosity_only(Method m) { return m == Method::Radiosity; }

bool parse_on_off(const std::string& name, const std::string& v) {
  if (v != "on" && v != "off")
    throw invalid_argument(name + ": expected on or off, got '" + v + "'");
  return v == "on";
}

/// One parameter a study can sweep: the methods it applies to (every method when `applies` is
/// null; `methods` names them for the error) and how it sets its value.
struct Param {
  const char* name;
  bool (*applies)(Method);
  const char* methods;
  void (*set)(RenderOptions& o, const std::string& name, const std::string& value);
};

constexpr const char* kPhotonMethods = "pm, pm-direct and lightmap";
constexpr const char* kPassMethods = "pm, pm-direct and sppm";
constexpr const char* kLightmapMethods = "radiosity, lightmap and pm with --gather-source lightmap";

/// Every parameter, in the order help texts list them.
const std::vector<Param>& params() {
  using O = RenderOptions;
  using S = const std::string&;
  static const std::vector<Param> table = {
      {"photons", is_pm, kPhotonMethods,
       [](O& o, S n, S v) {
         o.pm.global_photons = parse_count(n, v, 1, double(kMaxPhotons));
         o.budget_sized.global_photons = false;
       }},
      {"caustic-photons", is_pm, kPhotonMethods,
       [](O& o, S n, S v) {
         o.pm.caustic_photons = parse_count(n, v, 0, double(kMaxPhotons));
         o.budget_sized.caustic_photons = false;
       }},
      {"k", is_pm, kPhotonMethods,
       [](O& o, S n, S v) { o.pm.k = static_cast<uint32_t>(parse_count(n, v, 1, 100000)); }},
      {"gather-rays", pm_only, "pm",
       [](O& o, S n, S v) {
         try {
           std::tie(o.pm.gather_theta, o.pm.gather_phi) = parse_gather_rays(v);
         } catch (const invalid_argument& e) {
           throw invalid_argument(n + ": " + e.what());
         }
       }},
      {"cache-accuracy", pm_only, "pm",
       [](O& o, S n, S v) {
         o.pm.cache.accuracy = static_cast<float>(parse_real(n, v, 1e-3, 10));
       }},
      {"irradiance-cache", pm_only, "pm",
       [](O& o, S n, S v) { o.pm.irradiance_cache = parse_on_off(n, v); }},
      {"sampler", nullptr, "", [](O& o, S, S v) { o.sampler = parse_sampler_kind(v); }},
      {"termination", path_only, "path",
       [](O& o, S, S v) { o.termination = parse_termination(v); }},
      {"strategy", path_only, "path", [](O& o, S, S v) { o.strategy = parse_strategy(v); }},
      {"fractional-threshold", path_only, "path",
       [](O& o, S n, S v) {
         o.termination = Termination::Fractional;
         o.fractional_threshold = static_cast<float>(parse_real(n, v, 1e-9, 1 - 1e-6));
       }},
      {"rr-depth", nullptr, "",
       [](O& o, S n, S v) { o.rr_depth = static_cast<int>(parse_count(n, v, 1, kMaxPathDepth)); }},
      {"max-depth", nullptr, "",
       [](O& o, S n, S v) {
         o.max_depth =
             v == "-1" ? kMaxPathDepth : static_cast<int>(parse_count(n, v, 1, kMaxPathDepth));
       }},
      {"passes", renders_in_passes, kPassMethods,
       [](O& o, S n, S v) { o.passes = static_cast<uint32_t>(parse_count(n, v, 1, 1000000)); }},
      {"alpha", passes_or_vcm, "pm, pm-direct, sppm and vcm",
       [](O& o, S n, S v) {
         o.alpha = parse_real(n, v, 0, 1);
         if (!(o.alpha > 0))
           throw invalid_argument(n + ": expected a number in (0, 1], got '" + v + "'");
       }},
      {"radiosity-solver", radiosity_only, "radiosity",
       [](O& o, S, S v) { o.radiosity.solver = radiosity::parse_solver(v); }},
      {"hierarchical", radiosity_only, "radiosity",
       [](O& o, S n, S v) { o.radiosity.hierarchical = parse_on_off(n, v); }},
      {"radiosity-refine", radiosity_only, "radiosity",
       [](O& o, S n, S v) { o.radiosity.refine = parse_real(n, v, 1e-9, 0.5); }},
      // Which methods it applies to depends on pm's gather source too: checked in `set`.
      {"lightmap-texels", nullptr, kLightmapMethods,
       [](O& o, S n, S v) {
         need(o.method == Method::Radiosity || reads_lightmaps(o.method, o.pm.gather_source), n,
              kLightmapMethods, o.method);
         const uint64_t texels = parse_count(n, v, 16, double(1ull << 28));
         LightmapOptions& lm = o.method == Method::Radiosity ? o.radiosity.lightmap : o.pm.lightmap;
         lm.atlas.texels_per_meter = 0;
         lm.atlas.texel_budget = texels;
       }},
      // vcm, mlt and distribution (docs/bidirectional.md)
      {"vcm-mode", vcm_only, "vcm", [](O& o, S, S v) { o.vcm.mode = parse_vcm_mode(v); }},
      {"merge-radius", vcm_only, "vcm",
       [](O& o, S n, S v) { o.vcm.radius = static_cast<float>(parse_real(n, v, 1e-9, 1e9)); }},
      {"large-step-probability", mlt_only, "mlt",
       [](O& o, S n, S v) {
         o.mlt.large_step_probability = static_cast<float>(parse_real(n, v, 0, 1));
       }},
      {"mutation-sigma", mlt_only, "mlt",
       [](O& o, S n, S v) {
         o.mlt.mutation_sigma = static_cast<float>(parse_real(n, v, 1e-6, 1 - 1e-6));
       }},
      {"chains", mlt_only, "mlt",
       [](O& o, S n, S v) { o.mlt.chains = static_cast<uint32_t>(parse_count(n, v, 1, 1 << 24)); }},
      {"bootstrap", mlt_only, "mlt",
       [](O& o, S n, S v) {
         o.mlt.bootstrap = static_cast<uint32_t>(parse_count(n, v, 1, 1 << 28));
       }},
      {"branching", distribution_only, "distribution",
       [](O& o, S n, S v) {
         o.distribution.branching = static_cast<uint32_t>(parse_count(n, v, 1, 1024));
       }},
  };
  return table;
}

}  // namespace

const std::vector<std::string>& param_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const Param& p : params()) out.push_back(p.name);
    return out;
  }();
  return names;
}

void apply_param(RenderOptions& o, const std::string& name, const std::string& value) {
  const std::vector<Param>& table = params();
  const auto p =
      std::find_if(table.begin(), table.end(), [&](const Param& q) { return name == q.name; });
  if (p == table.end()) {
    std::string names;
    for (const std::string& n : param_names()) names += (names.empty() ? "" : ", ") + n;
    throw invalid_argument("unknown parameter '" + name + "' (expected " + names + ")");
  }
  if (p->applies) need(p->applies(o.method), name, p->methods, o.method);
  p->set(o, name, value);
  if (is_pm(o.method)) o.pm.validate();
  if (o.method == Method::Radiosity) o.radiosity.validate();
}

std::vector<Variant> make_variants(const std::vector<Method>& methods, const RenderOptions& base,
                                   const std::string& param,
                                   const std::vector<std::string>& values) {
  if (methods.empty()) throw invalid_argument("no methods to study");
  std::vector<Variant> out;
  for (Method m : methods) {
    RenderOptions o = base;
    o.method = m;
    // As caustic render without --photons, --caustic-photons and --spp: under a time budget
    // progressive pm sizes its passes for it (passes/pass_size.h); a swept count is given.
    o.budget_sized = {true, true, true};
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
