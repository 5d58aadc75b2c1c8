#include "passes/options.h"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace caustic {

namespace {

using std::invalid_argument;

constexpr std::array<MethodInfo, 8> kMethods = {{
    {Method::Raycast, "raycast", "L D E: emission and direct light at the first hit", false, false,
     false, false},
    {Method::Whitted, "whitted", "L [D] S* E: direct light, recursion through ideal specular",
     false, false, false, false},
    {Method::Path, "path", "L (S|D)* E: path tracing, light and BSDF sampling with MIS", false,
     false, true, true},
    {Method::Light, "light", "L (S|D)* E from the lights: light tracing, splatted", false, false,
     false, true},
    {Method::Pm, "pm",
     "two-pass photon mapping: caustic map, final gathering onto the global map, irradiance "
     "cache",
     true, true, true, false},
    {Method::PmDirect, "pm-direct", "photon mapping with the global map read at the first hit",
     true, false, true, false},
    {Method::Lightmap, "lightmap", "pm-direct with indirect light from lightmaps", true, false,
     true, false},
    {Method::Sppm, "sppm",
     "stochastic progressive photon mapping: visible points behind S chains, per-pixel radii "
     "shrinking with every photon pass, next-event estimation",
     true, false, true, false},
}};

}  // namespace

std::span<const MethodInfo> methods() { return kMethods; }

const MethodInfo& method_info(Method m) {
  for (const MethodInfo& i : kMethods)
    if (i.method == m) return i;
  throw invalid_argument("method_info: unknown method");
}

std::string method_list(std::string_view separator, std::string_view last_separator) {
  std::string s;
  for (size_t i = 0; i < kMethods.size(); ++i) {
    if (i > 0) s += i + 1 == kMethods.size() ? last_separator : separator;
    s += kMethods[i].name;
  }
  return s;
}

Method parse_method(std::string_view name) {
  for (const MethodInfo& i : kMethods)
    if (i.name == name) return i.method;
  throw invalid_argument("unknown method '" + std::string(name) + "' (expected " +
                         method_list(", ", " or ") + ")");
}

std::string_view method_name(Method m) { return method_info(m).name; }

bool uses_photon_maps(Method m) { return method_info(m).photon_maps; }

bool renders_in_passes(Method m) {
  return m == Method::Pm || m == Method::PmDirect || m == Method::Sppm;
}

Strategy parse_strategy(std::string_view name) {
  if (name == "mis") return Strategy::Mis;
  if (name == "light") return Strategy::Light;
  if (name == "bsdf") return Strategy::Bsdf;
  throw invalid_argument("unknown strategy '" + std::string(name) +
                         "' (expected mis, light or bsdf)");
}

std::string_view strategy_name(Strategy s) {
  switch (s) {
    case Strategy::Mis:
      return "mis";
    case Strategy::Light:
      return "light";
    case Strategy::Bsdf:
      return "bsdf";
  }
  return "?";
}

GatherSource parse_gather_source(std::string_view name) {
  if (name == "photons") return GatherSource::Photons;
  if (name == "lightmap") return GatherSource::Lightmap;
  throw invalid_argument("unknown gather source '" + std::string(name) +
                         "' (expected photons or lightmap)");
}

std::string_view gather_source_name(GatherSource s) {
  return s == GatherSource::Lightmap ? "lightmap" : "photons";
}

uint64_t parse_count(std::string_view text, uint64_t lo, uint64_t hi) {
  const std::string v(text);
  auto fail = [&]() -> uint64_t {
    throw invalid_argument("expected a whole number in [" + std::to_string(lo) + ", " +
                           std::to_string(hi) + "] (k, M and G suffixes allowed), got '" + v + "'");
  };
  if (v.empty()) return fail();
  double scale = 1;
  std::string digits = v;
  switch (digits.back()) {
    case 'k':
    case 'K':
      scale = 1e3;
      break;
    case 'M':
      scale = 1e6;
      break;
    case 'G':
      scale = 1e9;
      break;
    default:
      break;
  }
  if (scale != 1) digits.pop_back();
  if (digits.empty() || digits.find_first_not_of("0123456789.") != std::string::npos) return fail();
  char* end = nullptr;
  const double x = std::strtod(digits.c_str(), &end) * scale;
  if (*end != 0 || !std::isfinite(x) || x != std::floor(x) || x < static_cast<double>(lo) ||
      x > static_cast<double>(hi))
    return fail();
  return static_cast<uint64_t>(x);
}

std::pair<uint32_t, uint32_t> parse_gather_rays(std::string_view text) {
  const std::string v(text);
  auto fail = [&] {
    throw invalid_argument("expected N or MxN with 1 <= M x N <= 65536, got '" + v + "'");
  };
  auto number = [&](const std::string& t) -> uint64_t {
    if (t.empty() || t.size() > 6 || t.find_first_not_of("0123456789") != std::string::npos) fail();
    return std::stoull(t);
  };
  const size_t x = v.find('x');
  uint64_t m = 1, n = 1;
  if (x == std::string::npos) {
    const uint64_t total = number(v);
    if (total < 1 || total > 65536) fail();
    const double ideal = std::sqrt(total / kPi);
    for (uint64_t d = 1; d <= total; ++d)
      if (total % d == 0 && std::fabs(d - ideal) < std::fabs(m - ideal)) m = d;
    n = total / m;
  } else {
    m = number(v.substr(0, x));
    n = number(v.substr(x + 1));
    if (m < 1 || n < 1 || m * n > 65536) fail();
  }
  return {static_cast<uint32_t>(m), static_cast<uint32_t>(n)};
}

float default_search_radius(const Bounds& bounds) {
  const float diagonal = length(bounds.extent());
  return kDefaultSearchRadiusFraction * (std::isfinite(diagonal) && diagonal > 0 ? diagonal : 1.0f);
}

void PhotonMappingOptions::validate() const {
  auto fail = [](const std::string& what) { throw invalid_argument(what); };
  if (global_photons > kMaxPhotons) fail("photons must be in 0..2^31");

  if (caustic_photons > kMaxPhotons) fail("caustic photons must be in 0..2^31");
  if (shadow_photons > kMaxPhotons) fail("shadow photons must be in 0..2^31");
  if (k < 1 || k > 100000) fail("k must be in 1..100000");
  if (caustic_k < 1 || caustic_k > 100000) fail("caustic k must be in 1..100000");
  if (shadow_k < 1 || shadow_k > 64) fail("shadow k must be in 1..64");
  if (!(max_radius >= 0) || !std::isfinite(max_radius))
    fail("max radius must be finite and >= 0 (0 = from the scene)");
  if (filter != Filter::Box && filter != Filter::Cone && filter != Filter::Gaussian)
    fail("unknown filter");
  if (!(flatten >= 1) || !std::isfinite(flatten)) fail("flatten must be >= 1");
  if (!(radiance_photon_fraction > 0 && radiance_photon_fraction <= 1))
    fail("radiance photon fraction must be in (0, 1]");
  if (gather_theta < 1 || gather_phi < 1 || uint64_t(gather_theta) * gather_phi > 65536)
    fail("gather rays must be 1..65536 (M x N strata)");
  cache.validate();
  if (!(glossy_roughness >= 0 && glossy_roughness <= 1))
    fail("glossy roughness threshold must be in [0, 1]");
  if (gather_source != GatherSource::Photons && gather_source != GatherSource::Lightmap)
    fail("unknown gather source");
  lightmap.validate();
}

void RenderOptions::validate() const {
  method_info(method);  // throws for a value outside the enum
  if (spp == 0 && time_budget <= 0) throw invalid_argument("spp must be at least 1");
  if (!(time_budget >= 0) || !std::isfinite(time_budget))
    throw invalid_argument("time budget must be finite and >= 0 seconds");
  if (max_depth < 1 || max_depth > kMaxPathDepth)
    throw invalid_argument("max depth must be in 1.." + std::to_string(kMaxPathDepth));
  if (rr_depth < 1) throw invalid_argument("rr depth must be at least 1");
  if (termination == Termination::Fractional &&
      !(fractional_threshold > 0 && fractional_threshold < 1))
    throw invalid_argument("fractional_threshold must lie in (0, 1)");
  sampler_kind_name(sampler);  // throws for an invalid kind
  if (passes > 1 && !renders_in_passes(method))
    throw invalid_argument("passes apply to methods pm, pm-direct and sppm only");
  validate_alpha(alpha);
  if (uses_photon_maps(method)) pm.validate();
  if (sample_end > 0 && !(sample_begin < sample_end && sample_end <= spp))
    throw invalid_argument("sample range must satisfy begin < end <= spp");
  if (partial() && time_budget > 0)
    throw invalid_argument("a partial render (crop or sample range) needs spp, not a time budget");
  if (pass_end > 0 && !((method == Method::Pm || method == Method::PmDirect) && passes > 1 &&
                        pass_begin < pass_end && pass_end <= passes))
    throw invalid_argument(
        "pass range must satisfy begin < end <= passes, with passes > 1 of pm or pm-direct");
  if (sample_end > 0 && passes > 1)
    throw invalid_argument("a render in photon passes splits by pass range, not sample range");
  if (pm.loaded_maps &&
      (passes > 1 || (renders_in_passes(method) && time_budget > 0 && passes != 1)))
    throw invalid_argument(
        "loaded photon maps are one pass's: progressive passes shoot their own (use --passes 1)");
  if (pm.loaded_maps && method == Method::Sppm)
    throw invalid_argument("sppm shoots its own photons every pass: it cannot use loaded maps");
  if (!crop.empty() && method == Method::Light)
    throw invalid_argument("light tracing splats anywhere in the frame: it cannot render a crop");
}

}  // namespace caustic
