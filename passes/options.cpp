#include "passes/options.h"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace caustic {

namespace {

using std::invalid_argument;

constexpr std::array<MethodInfo, 13> kMethods = {{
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
    // Radiosity misses L S+ D ... (caustics: ideal specular surfaces are no patches) and
    // its solution is a finite-element approximation with a meshing bias.
    {Method::Radiosity, "radiosity",
     "L [D] S* E with indirect diffuse light from a radiosity solution on the lightmap texels",
     false, false, false, false},
    {Method::Bdpt, "bdpt",
     "L (S|D)* E: bidirectional path tracing, every (s, t) connection weighted by the power "
     "heuristic, light-path connections to the camera splatted",
     false, false, true, true},
    {Method::Vcm, "vcm",
     "vertex connection and merging: bdpt's connections and progressive photon merging under "
     "one MIS (--vcm-mode)",
     false, false, true, false},
    {Method::Mlt, "mlt",
     "primary-sample-space Metropolis light transport over bdpt's path sampler (--spp: "
     "mutations per pixel)",
     false, false, true, false},
    {Method::Distribution, "distribution",
     "L (S|D)* E to a fixed depth: Cook's distribution ray tracing, --branching BSDF rays at "
     "every non-ideal vertex",
     false, false, false, false},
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

VcmMode parse_vcm_mode(std::string_view name) {
  if (name == "vcm") return VcmMode::Vcm;
  if (name == "bpt") return VcmMode::Bpt;
  if (name == "ppm") return VcmMode::Ppm;
  if (name == "bpm") return VcmMode::Bpm;
  throw invalid_argument("unknown vcm mode '" + std::string(name) +
                         "' (expected vcm, bpt, ppm or bpm)");
}

std::string_view vcm_mode_name(VcmMode m) {
  switch (m) {
    case VcmMode::Vcm:
      return "vcm";
    case VcmMode::Bpt:
      return "bpt";
    case VcmMode::Ppm:
      return "ppm";
    case VcmMode::Bpm:
      return "bpm";
  }
  return "?";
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

namespace {

void fail(const std::string& what) { throw invalid_argument(what); }

/// PhotonMappingOptions::validate's first half: the photon counts and the neighbour counts.
void validate_counts(const PhotonMappingOptions& o) {
  if (o.global_photons > kMaxPhotons) fail("photons must be in 0..2^31");
  if (o.caustic_photons > kMaxPhotons) fail("caustic photons must be in 0..2^31");
  if (o.shadow_photons > kMaxPhotons) fail("shadow photons must be in 0..2^31");
  if (o.k < 1 || o.k > 100000) fail("k must be in 1..100000");
  if (o.caustic_k < 1 || o.caustic_k > 100000) fail("caustic k must be in 1..100000");
  if (o.shadow_k < 1 || o.shadow_k > 64) fail("shadow k must be in 1..64");
}

/// Its second half: the density estimate (radius, filter, flattening), the radiance photons
/// and the final gather.
void validate_estimates(const PhotonMappingOptions& o) {
  if (!(o.max_radius >= 0) || !std::isfinite(o.max_radius))
    fail("max radius must be finite and >= 0 (0 = from the scene)");
  if (o.filter != Filter::Box && o.filter != Filter::Cone && o.filter != Filter::Gaussian)
    fail("unknown filter");
  if (!(o.flatten >= 1) || !std::isfinite(o.flatten)) fail("flatten must be >= 1");
  if (!(o.radiance_photon_fraction > 0 && o.radiance_photon_fraction <= 1))
    fail("radiance photon fraction must be in (0, 1]");
  if (o.gather_theta < 1 || o.gather_phi < 1 || uint64_t(o.gather_theta) * o.gather_phi > 65536)
    fail("gather rays must be 1..65536 (M x N strata)");
}

/// RenderOptions::validate's first part: samples, budget, depths, termination, sampler.
void validate_sampling(const RenderOptions& o) {
  if (o.spp == 0 && o.time_budget <= 0) fail("spp must be at least 1");
  if (!(o.time_budget >= 0) || !std::isfinite(o.time_budget))
    fail("time budget must be finite and >= 0 seconds");
  if (o.max_depth < 1 || o.max_depth > kMaxPathDepth)
    fail("max depth must be in 1.." + std::to_string(kMaxPathDepth));
  if (o.rr_depth < 1) fail("rr depth must be at least 1");
  if (o.termination == Termination::Fractional &&
      !(o.fractional_threshold > 0 && o.fractional_threshold < 1))
    fail("fractional_threshold must lie in (0, 1)");
  sampler_kind_name(o.sampler);  // throws for an invalid kind
}

/// What partial renders allow: sample and pass ranges.
void validate_ranges(const RenderOptions& o) {
  if (o.sample_end > 0 && !(o.sample_begin < o.sample_end && o.sample_end <= o.spp))
    fail("sample range must satisfy begin < end <= spp");
  if (o.partial() && o.time_budget > 0)
    fail("a partial render (crop or sample range) needs spp, not a time budget");
  if (o.pass_end > 0 && !((o.method == Method::Pm || o.method == Method::PmDirect) &&
                          o.passes > 1 && o.pass_begin < o.pass_end && o.pass_end <= o.passes))
    fail("pass range must satisfy begin < end <= passes, with passes > 1 of pm or pm-direct");
  if (o.sample_end > 0 && o.passes > 1)
    fail("a render in photon passes splits by pass range, not sample range");
}

/// Which methods can render a crop (not those that splat light paths anywhere in the frame)
/// and a sample range (not mlt).
void validate_splits(const RenderOptions& o) {
  const bool splats =
      o.method == Method::Bdpt || o.method == Method::Vcm || o.method == Method::Mlt;
  if (!o.crop.empty() && o.method == Method::Light)
    fail("light tracing splats anywhere in the frame: it cannot render a crop");
  if (!o.crop.empty() && splats)
    fail(std::string(method_name(o.method)) +
         " splats light paths anywhere in the frame: it cannot render a crop");
  if (o.sample_end > 0 && o.method == Method::Mlt)
    fail("mlt's Markov chains are not split by samples: it cannot render a sample range");
}

/// What loaded photon maps allow: one pass's maps.
void validate_loaded_maps(const RenderOptions& o) {
  if (!o.pm.loaded_maps) return;
  if (o.passes > 1 || (renders_in_passes(o.method) && o.time_budget > 0 && o.passes != 1))
    fail("loaded photon maps are one pass's: progressive passes shoot their own (use --passes 1)");
  if (o.method == Method::Sppm)
    fail("sppm shoots its own photons every pass: it cannot use loaded maps");
}

}  // namespace

void PhotonMappingOptions::validate() const {
  validate_counts(*this);
  validate_estimates(*this);
  cache.validate();
  if (!(glossy_roughness >= 0 && glossy_roughness <= 1))
    fail("glossy roughness threshold must be in [0, 1]");
  if (gather_source != GatherSource::Photons && gather_source != GatherSource::Lightmap)
    fail("unknown gather source");
  lightmap.validate();
}

void BdptOptions::validate() const {
  if (strategy_depth < 0 || strategy_depth > 8)
    throw invalid_argument("strategy depth must be in 0..8");
}

void VcmOptions::validate() const {
  if (mode != VcmMode::Vcm && mode != VcmMode::Bpt && mode != VcmMode::Ppm && mode != VcmMode::Bpm)
    throw invalid_argument("unknown vcm mode");
  if (!(radius >= 0) || !std::isfinite(radius))
    throw invalid_argument("vcm radius must be finite and >= 0 metres (0 = from the scene)");
}

void MltOptions::validate() const {
  if (!(large_step_probability >= 0 && large_step_probability <= 1))
    throw invalid_argument("large step probability must be in [0, 1]");
  if (!(mutation_sigma > 0 && mutation_sigma < 1))
    throw invalid_argument("mutation sigma must be in (0, 1)");
  if (chains < 1 || chains > (1u << 24)) throw invalid_argument("chains must be in 1..2^24");
  if (bootstrap > (1u << 28))
    throw invalid_argument("bootstrap samples must be in 1..2^28 (0: from the render's size)");
}

uint32_t mlt_bootstrap_samples(const RenderOptions& o, uint64_t pixels) {
  if (o.mlt.bootstrap > 0) return o.mlt.bootstrap;
  const uint64_t mutations = o.time_budget > 0 ? 4 * pixels : uint64_t{o.spp} * pixels;
  return static_cast<uint32_t>(
      std::max<uint64_t>(std::min<uint64_t>(kMltBootstrap, mutations), o.mlt.chains));
}

void DistributionOptions::validate() const {
  if (branching < 1 || branching > 1024) throw invalid_argument("branching must be in 1..1024");
  if (max_depth < 1 || max_depth > kMaxPathDepth)
    throw invalid_argument("distribution depth must be in 1.." + std::to_string(kMaxPathDepth));
}

void RenderOptions::validate() const {
  method_info(method);  // throws for a value outside the enum
  validate_sampling(*this);
  if (passes > 1 && !renders_in_passes(method))
    fail("passes apply to methods pm, pm-direct and sppm only");
  validate_alpha(alpha);
  if (uses_photon_maps(method)) pm.validate();
  if (method == Method::Radiosity) radiosity.validate();
  validate_ranges(*this);
  validate_loaded_maps(*this);
  validate_splits(*this);
  validate_solver_options();
}

void RenderOptions::validate_solver_options() const {
  if (method == Method::Bdpt) bdpt.validate();
  if (method == Method::Vcm) vcm.validate();
  if (method == Method::Mlt) mlt.validate();
  if (method == Method::Distribution) distribution.validate();
}

}  // namespace caustic
