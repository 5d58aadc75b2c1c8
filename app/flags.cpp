#include "app/flags.h"

#include <cstdio>
#include <stdexcept>

#include "app/common.h"
#include "passes/analysis.h"
#include "passes/options.h"

namespace caustic::app {

using cli::UsageError;

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
std::string num(uint64_t v) { return std::to_string(v); }

/// The flags of bdpt, vcm, mlt and distribution (docs/bidirectional.md).
std::vector<FlagDef> solver_rows() {
  const RenderOptions r;
  const DistributionOptions& dist = r.distribution;
  const MltOptions& mlt = r.mlt;
  return {
      {"--strategy-images", "", "DIR",
       "bdpt: also write every (s, t) strategy's image with and without its MIS weight "
       "(s<S>-t<T>.exr, s<S>-t<T>-weighted.exr, paths of up to " +
           std::to_string(r.bdpt.strategy_depth) +
           " bounces) and a contact sheet (strategies.png) into DIR (created; its parent must "
           "exist)",
       ""},
      {"--vcm-mode", "", "vcm|bpt|ppm|bpm",
       "vcm: connection and merging, connection only (bdpt), merging at the first diffuse "
       "vertex (progressive photon mapping) or at every vertex (bidirectional photon mapping)",
       std::string(vcm_mode_name(r.vcm.mode))},
      {"--merge-radius", "", "METRES",
       "vcm: merging radius of the first iteration in metres, 1e-9..1e9",
       num(100.0 * kVcmRadiusFraction) + "% of the scene's bounding-box diagonal"},
      {"--large-step-probability", "", "P",
       "mlt: probability that a mutation redraws the whole path (a large step), in [0, 1]",
       num(mlt.large_step_probability)},
      {"--mutation-sigma", "", "S",
       "mlt: deviation of a small step's Gaussian in primary sample space, in (0, 1)",
       num(mlt.mutation_sigma)},
      {"--chains", "", "N",
       "mlt: Markov chains, 1..16777216 (k, M allowed); at most a sixteenth of the mutations",
       num(uint64_t(mlt.chains))},
      {"--bootstrap", "", "N",
       "mlt: bootstrap samples that estimate the normalisation b and start the chains, "
       "1..268435456 (k, M allowed)",
       num(uint64_t(kMltBootstrap)) +
           ", at most the render's mutations (--spp x pixels; with --time 4 per pixel), at "
           "least --chains"},
      {"--branching", "", "N",
       "distribution: BSDF-sampled child rays at every non-ideal vertex, 1..1024",
       num(uint64_t(dist.branching))},
      {"--force", "", "",
       "distribution: render even when the estimated ray count exceeds " +
           num(kDistributionForceRays) + " (hours)",
       ""},
  };
}

/// The flags of every subcommand that renders, its outputs, the method and its sampling.
std::vector<FlagDef> general_flags() {
  const RenderOptions r;
  const DistributionOptions& dist = r.distribution;
  std::string methods;
  for (const MethodInfo& m : caustic::methods())
    methods +=
        (methods.empty() ? "" : "; ") + std::string(m.name) + " (" + std::string(m.summary) + ")";
  const std::string max_depth = std::to_string(kMaxPathDepth);
  return {
      // ---- every subcommand that renders or analyses a scene
      {"--width",
       "",
       "W",
       "image width in pixels, 1.." + std::to_string(kMaxImageSide),
       "512, or from --height and the camera's aspect ratio",
       {{"study", "64, or from --height and the camera's aspect ratio",
         "a study renders each method many times"}}},
      {"--height", "", "H", "image height in pixels, 1.." + std::to_string(kMaxImageSide),
       "width / the camera's aspectRatio, else square"},
      {"--camera", "", "NAME", "camera node by name", "the first camera, depth first"},
      {"--seed", "", "S",
       "random seed, a non-negative integer; equal seeds give bit-identical "
       "results at any thread count",
       "0"},
      {"--sampler", "", "NAME",
       "sample sequence: independent | stratified | halton | hammersley | sobol (for photon "
       "shooting: the emission sequence; docs/sampling.md)",
       std::string(sampler_kind_name(r.sampler))},
      {"--threads", "", "T", "worker threads, 0 = one per core, 0..1024", "0"},
      {"--traversal", "", "robust|fast",
       "Embree ray traversal: robust (watertight at shared edges) or fast (Embree's default "
       "mode, about 20% cheaper rays, a few rays slip through edges; docs/architecture.md)",
       "robust"},
      {"--quiet", "-q", "",
       "print nothing on success: no progress bars, no summary (warnings about the input "
       "still go to stderr)",
       ""},
      {"--verbose", "-v", "",
       "everything on stderr: the summary, notes and the full statistics block (what --stats "
       "writes as JSON)",
       ""},
      // ---- outputs
      {"--output",
       "-o",
       "OUT.exr",
       "output image, its format from the extension: .exr (32-bit float linear OpenEXR with "
       "every layer and the run's metadata), .png, .jpg (8-bit sRGB, clamped), .tif, .hdr "
       "(float linear), or any other format OpenImageIO writes",
       "render.exr",
       {{"bake", "baked.gltf", "bake writes a scene (OUT.gltf), its lightmaps beside it"},
        {"merge", "merged.exr", ""}}},
      {"--out",
       "",
       "DIR",
       "where the output goes: maps and study write a folder (created; its parent must exist), "
       "compare its false-colour difference image (DIFF.png, or any format -o takes)",
       "",
       {{"study", "study", ""}}},
      {"--preview", "", "OUT.png", "also an 8-bit sRGB PNG preview (clamped; not for measuring)",
       ""},
      {"--stats", "", "OUT.json", "also the run's statistics as JSON", ""},
      {"--json", "", "OUT.json", "also the inventory, path classes and decisions as JSON", ""},
      {"--aov", "", "LIST",
       "extra EXR layers, comma separated: albedo, normal, depth, variance (of each pixel's "
       "mean); photon-mapping methods also direct, specular, caustic, indirect, cache",
       "none"},
      // ---- farm rendering (docs/farm.md)
      {"--crop", "", "x0,y0,x1,y1",
       "render only this pixel window of the frame (x1, y1 exclusive) into a partial EXR for "
       "caustic merge (display window: the whole frame; data window: the crop)",
       "the whole frame"},
      {"--sample-range", "", "A:B",
       "render only samples A..B-1 of each pixel (of --spp in all), seeded as in the whole "
       "render, into a partial EXR for caustic merge",
       "all samples"},
      {"--pass-range", "", "A:B",
       "pm, pm-direct with --passes N: run only photon passes A..B-1 (0-based, of N), each "
       "with the seed and radii of its pass index, into a partial EXR for caustic merge (not "
       "sppm: its passes depend on the earlier ones)",
       "all passes"},
      {"--load-maps", "", "FILE",
       "render with the photon maps of FILE (caustic maps --save) instead of shooting them; "
       "the file fixes the photon counts",
       "shoot them"},
      {"--save", "", "FILE",
       "also write the shot photons (global, caustic, shadow) to FILE for caustic render "
       "--load-maps; with --save, --out is optional",
       ""},
      // ---- the method and its sampling
      {"--method", "", "NAME", methods, std::string(method_name(r.method))},
      {"--spp",
       "",
       "N",
       "samples per pixel (light: light paths per pixel), 1..10000000 (k, M allowed)",
       std::to_string(r.spp),
       {{"maps", "4", "the views show the maps, not a converged image"}}},
      {"--time", "", "SECONDS",
       "render progressively until this wall-clock budget (seconds) is spent; overrides "
       "--spp (pm, pm-direct, sppm: photon passes of --spp samples each run until it is spent, "
       "photon shooting, maps and cache inside it; pm, pm-direct without --passes: each pass "
       "stores 1/10 of the default photon counts and renders 4 spp, unless --photons, "
       "--caustic-photons or --spp is given)",
       "off"},
      {"--passes", "", "N",
       "pm, pm-direct, sppm: photon passes, 1..1000000, each with fresh photons, radii shrunk "
       "by the progressive rule and --spp samples per pixel; the image is their mean (pm: 1 = "
       "one-pass photon mapping). With --time: at most N passes, then pm and pm-direct render "
       "eye samples with the last maps until the budget is spent, sppm stops",
       "1 (sppm: 8); with --time, until spent"},
      {"--alpha", "", "A",
       "pm, pm-direct, sppm, vcm: the progressive radius rule's alpha (r^2 of pass i + 1, vcm: "
       "of iteration i + 1, is pass i's times (i + A) / (i + 1)), in (0, 1] (1 keeps the radius)",
       "2/3"},
      {"--max-depth",
       "",
       "D",
       "most scattering events per path, 1.." + max_depth +
           ", or -1: no limit (Russian roulette ends paths; a safety stop at " + max_depth +
           " bounces)",
       "-1",
       {{"render --method distribution", std::to_string(dist.max_depth),
         "distribution has no roulette: its rays grow as --branching^depth"}}},
      {"--rr-depth", "", "D", "bounces before Russian roulette starts, 1.." + max_depth,
       std::to_string(r.rr_depth)},
      {"--termination", "", "rr|fractional",
       "how walks end: Russian roulette (unbiased) or fractional termination (ends a walk "
       "once its throughput falls below --fractional-threshold; biased). render: path only; "
       "maps: the photon paths",
       "rr"},
      {"--fractional-threshold", "", "F",
       "throughput (largest channel) below which --termination fractional ends a walk, in "
       "(0, 1)",
       num(r.fractional_threshold)},
      {"--strategy", "", "mis|light|bsdf",
       "path: direct light by light and BSDF sampling with MIS, light sampling only, or BSDF "
       "sampling only (misses point lights)",
       std::string(strategy_name(r.strategy))},
      {"--texture-filter", "", "footprint|bilinear",
       "texture lookups: footprint (OpenImageIO's TextureSystem, MIP-mapped and anisotropic "
       "over a pixel's footprint at the hit; docs/textures.md) or bilinear (the finest level "
       "only; aliases at a distance unless many samples per pixel average it)",
       "footprint"},
  };
}

/// The photon-mapping, map and lightmap flags.
std::vector<FlagDef> photon_flags() {
  const RenderOptions r;
  const PhotonMappingOptions& pm = r.pm;
  const LightmapOptions lm = default_render_lightmap();
  const RadiosityOptions ro;
  return {
      // ---- photon mapping
      {"--photons",
       "",
       "N",
       "photons stored in the global map, 0..2^31 (k, M allowed; 0: no global map)",
       num(pm.global_photons),
       {{"bake", num(kBakeDefaultPhotons),
         "a lightmap is read without final gathering, so it needs five times more photons"}}},
      {"--caustic-photons", "", "N",
       "photons stored in the caustic map, 0..2^31 (k, M allowed; 0: no caustic map)",
       num(pm.caustic_photons)},
      {"--shadow-photons", "", "N",
       "photons stored in the shadow map, 0..2^31 (k, M allowed; render: used with "
       "--shadow-map on)",
       num(pm.shadow_photons)},
      {"--max-emitted", "", "N",
       "cap on photon paths emitted per map, 0..2^42 (k, M, G allowed; 0: 64 x the map's "
       "target)",
       "0"},
      {"--k", "", "K", "photons per global-map estimate, 1..100000", num(uint64_t(pm.k))},
      {"--caustic-k", "", "K", "photons per caustic-map estimate, 1..100000",
       num(uint64_t(pm.caustic_k))},
      {"--max-radius", "", "METRES", "photon search radius limit in metres, 1e-9..1e9",
       "5% of the scene's bounding-box diagonal"},
      {"--filter", "", "box|cone|gaussian", "density-estimation filter", "cone"},
      {"--gather-rays", "", "N|MxN",
       "pm: final-gather rays per point, N or M x N (theta x phi) strata, 1..65536",
       std::to_string(pm.gather_theta * pm.gather_phi) + " = " + std::to_string(pm.gather_theta) +
           "x" + std::to_string(pm.gather_phi)},
      {"--gather-source", "", "photons|lightmap",
       "pm: final-gather ends on Lambertian surfaces read radiance photons or the lightmaps",
       std::string(gather_source_name(pm.gather_source))},
      {"--cache-accuracy", "", "A",
       "pm: irradiance cache accuracy, Ward's a: a record is used within a x its radius, in "
       "(0, 10] (smaller: more records)",
       num(pm.cache.accuracy)},
      {"--cache-min-pixels", "", "P",
       "pm: smallest record radius, in pixel footprints (the world size of a pixel at the "
       "record), > 0",
       num(pm.cache.min_pixels)},
      {"--cache-max-pixels", "", "P", "pm: largest record radius, in pixel footprints, >= min",
       num(pm.cache.max_pixels)},
      // ---- which maps and passes run (docs/analysis.md)
      {"--caustic-map", "", "auto|on|off",
       "shoot the caustic map (L S+ D); auto: when the scene analysis finds caustics the "
       "camera sees",
       "auto"},
      {"--global-map", "", "auto|on|off",
       "shoot the global map and run the indirect pass; auto: when indirect light (L D D) "
       "reaches what the camera sees",
       "auto"},
      {"--shadow-map", "", "auto|on|off",
       "skip shadow rays where shadow photons agree (Jensen); auto: when the cost model says "
       "it saves time",
       "auto"},
      {"--irradiance-cache", "", "auto|on|off",
       "pm: cache final-gathered irradiance at Lambertian points; auto: when the indirect pass "
       "runs and the camera sees Lambertian surfaces",
       "auto"},
      {"--lightmaps", "", "auto|on|off",
       "bake lightmaps in the shooting pass; auto: when the method reads them", "auto"},
      // ---- lightmaps
      {"--lightmap-texels-per-meter", "", "T",
       "lightmap texel density per metre of surface, 1e-3..1e6", "from --lightmap-texels"},
      {"--lightmap-texels", "", "N",
       "total texel budget of all lightmap atlases (one per mesh), 16..2^28 (k, M allowed); "
       "radiosity's patches (--method radiosity, --solver radiosity) default to " +
           num(uint64_t(ro.lightmap.atlas.texel_budget)),
       num(lm.atlas.texel_budget)},
      {"--lightmap-filter",
       "",
       "R",
       "lightmap box filter radius in texels within each chart, 0..8",
       std::to_string(lm.filter_radius),
       {{"maps", "0", "the dumps show the raw texels"}}},
  };
}

/// The radiosity, bake, inspect and study flags.
std::vector<FlagDef> tool_flags() {
  const AnalysisOptions ao;
  const RadiosityOptions ro;
  return {
      // ---- radiosity (docs/radiosity.md)
      {"--solver", "", "photons|radiosity",
       "what fills the lightmaps: the global photon map, or a radiosity solution on the texels "
       "(then the --radiosity-* flags and --hierarchical apply)",
       "photons"},
      {"--radiosity-solver", "", "jacobi|gauss-seidel|shooting",
       "radiosity: Jacobi or Gauss-Seidel gathering, or Southwell shooting (progressive "
       "refinement, with the ambient term when stopped early)",
       std::string(radiosity::solver_name(ro.solver))},
      {"--radiosity-tolerance", "", "R",
       "radiosity: stop when the residual (unshot power over emitted power) is at most R, in "
       "(0, 1)",
       num(ro.tolerance)},
      {"--radiosity-iterations", "", "N", "radiosity: most solver iterations per solve, 1..1000000",
       num(uint64_t(ro.max_iterations))},
      {"--radiosity-time", "", "SECONDS",
       "radiosity: wall-clock budget of each solve in seconds, > 0 (it stops at the end of the "
       "iteration that spends it)",
       "none"},
      {"--hierarchical", "", "on|off",
       "radiosity: hierarchical links refined by the BF oracle with push-pull (Hanrahan et al. "
       "1991), or off: the full matrix of all texel pairs (O(n^2))",
       ro.hierarchical ? "on" : "off"},
      {"--radiosity-refine", "", "EPS",
       "radiosity: hierarchical links are split while they carry more than EPS of the power the "
       "patches send out (emitted and reflected), in (0, 1)",
       num(ro.refine)},
      {"--radiosity-direct", "", "trace|lightmap",
       "radiosity: direct light by next-event estimation at every pixel (trace) or read from the "
       "lightmaps with the indirect light",
       ro.direct_from_lightmap ? "lightmap" : "trace"},
      // ---- bake
      {"--bake-mode", "", "lightmap|unlit",
       "how the baked light reaches viewers: lightmap (each material gains a MOZ_lightmap "
       "texture on TEXCOORD_1, which the engine multiplies by the albedo: three.js-based "
       "engines) or unlit (KHR_materials_unlit materials whose base colour texture holds "
       "emission + albedo x irradiance / pi: any viewer, no view-dependent shading)",
       "lightmap"},
      // ---- inspect
      {"--eye-rays", "", "N", "pilot camera rays, 1..16777216 (k, M allowed)",
       num(uint64_t(ao.eye_rays))},
      {"--pilot-photons", "", "N",
       "pilot photons stored like the global map's, 0..16777216 (k, M allowed; the caustic "
       "pilot stores a quarter)",
       num(uint64_t(ao.global_photons))},
      // ---- study
      {"--preset", "", "NAME",
       "a built-in study on a shipped scene (docs/study.md); the other flags override its "
       "settings",
       ""},
      {"--methods", "", "LIST", "methods to compare, comma separated: " + method_list(", ", ", "),
       "path"},
      {"--budgets", "", "LIST",
       "equal time: wall-clock seconds per render, comma separated, each in [0.001, 1e6]",
       "0.5,1,2,4"},
      {"--spp-budgets", "", "LIST",
       "equal samples instead: samples per pixel per render, comma separated whole numbers in "
       "[1, 1e7]",
       ""},
      {"--repeats", "", "R",
       "independent renders per method and budget, repeat r with seed S + r, 2..10000", "4"},
      {"--reference", "", "REF.exr",
       "reference image of the study's size, linear floating-point values in any format caustic "
       "reads (EXR, float TIFF, HDR, ...: OpenEXR, stb_image or OpenImageIO; 8- and 16-bit "
       "images are refused); an EXR's variance.R/G/B layer, as caustic render --aov variance "
       "writes, gives its noise",
       ""},
      {"--analytic", "", "V",
       "exact radiance of every pixel in W m^-2 sr^-1, >= 0 (e.g. 20 for scenes/furnace-0.95)", ""},
      {"--reference-time", "", "SECONDS",
       "without --reference/--analytic: render the reference with path for this long",
       "20 x the largest budget"},
      {"--reference-spp", "", "N",
       "with --spp-budgets: the rendered reference's samples per pixel, 1..1e8",
       "20 x the largest budget"},
      {"--param", "", "NAME=V1,V2,...", "sweep one method parameter (see caustic study --help)",
       "none"},
      {"--help", "-h", "", "print this help", ""},
  };
}

/// The photon-mapping, map, lightmap, radiosity, bake, inspect and study flags.
std::vector<FlagDef> photon_and_tool_flags() {
  std::vector<FlagDef> flags = photon_flags();
  for (FlagDef& f : tool_flags()) flags.push_back(std::move(f));
  return flags;
}

std::vector<FlagDef> make_table() {
  std::vector<FlagDef> t = general_flags();
  const std::vector<FlagDef> more = photon_and_tool_flags();
  t.insert(t.end(), more.begin(), more.end());
  return t;
}

}  // namespace

std::string FlagDef::default_for(std::string_view command) const {
  std::string text = default_text;
  for (const DefaultOverride& o : overrides)
    if (o.command == command) text = o.default_text + (o.why.empty() ? "" : ": " + o.why);
  // A method's own default ("render --method distribution") follows the command's.
  const std::string method_prefix = std::string(command) + " --method ";
  for (const DefaultOverride& o : overrides)
    if (o.command.rfind(method_prefix, 0) == 0)
      text += "; " + o.command.substr(command.size() + 1) + ": " + o.default_text +
              (o.why.empty() ? "" : " (" + o.why + ")");
  return text;
}

const std::vector<FlagDef>& flag_table() {
  static const std::vector<FlagDef> table = [] {
    std::vector<FlagDef> t = make_table();
    for (FlagDef& f : solver_rows()) t.push_back(std::move(f));
    return t;
  }();
  return table;
}

const FlagDef& flag_def(std::string_view name) {
  for (const FlagDef& f : flag_table())
    if (f.name == name) return f;
  throw std::logic_error("flag table: no flag " + std::string(name));
}

std::vector<cli::FlagSpec> command_flags(std::string_view command,
                                         const std::vector<std::string_view>& names) {
  std::vector<cli::FlagSpec> specs;
  auto add = [&](std::string_view name) {
    const FlagDef& f = flag_def(name);
    const std::string d = f.default_for(command);
    specs.push_back({f.name, f.short_name, f.value_name,
                     f.meaning + (d.empty() ? "" : " (default: " + d + ")")});
  };
  for (std::string_view n : names) add(n);
  add("--help");
  return specs;
}

std::string markdown_flags(std::string_view command, const std::vector<std::string_view>& names) {
  std::string s = "| flag | meaning | default |\n| --- | --- | --- |\n";
  auto cell = [](std::string t) {
    std::string o;
    for (char c : t) o += c == '|' ? std::string("\\|") : std::string(1, c);
    return o;
  };
  for (std::string_view n : names) {
    const FlagDef& f = flag_def(n);
    std::string flag = "`" + (f.short_name.empty() ? "" : f.short_name + ", ") + f.name +
                       (f.value_name.empty() ? "" : " " + f.value_name) + "`";
    const std::string d = f.default_for(command);
    s += "| " + cell(flag) + " | " + cell(f.meaning) + " | " + cell(d.empty() ? "" : d) + " |\n";
  }
  return s;
}

const std::vector<std::string_view>& common_flag_names() {
  static const std::vector<std::string_view> names = {"--width",     "--height",  "--camera",
                                                      "--seed",      "--sampler", "--threads",
                                                      "--traversal", "--quiet",   "--verbose"};
  return names;
}

std::vector<std::string_view> join(std::initializer_list<std::vector<std::string_view>> lists) {
  std::vector<std::string_view> out;
  for (const auto& l : lists) out.insert(out.end(), l.begin(), l.end());
  return out;
}

CommonOptions parse_common(const cli::Args& args) {
  CommonOptions c;
  c.scene = args.positionals().empty() ? default_scene() : args.positionals()[0];
  c.camera = args.get("--camera");
  c.width = static_cast<int>(args.integer("--width", 0, 1, kMaxImageSide));
  c.height = static_cast<int>(args.integer("--height", 0, 1, kMaxImageSide));
  c.seed = args.unsigned_integer("--seed", 0);
  c.sampler = parse_choice("--sampler", args.text("--sampler", "sobol"), parse_sampler_kind);
  c.threads = static_cast<int>(args.integer("--threads", 0, 0, 1024));
  c.traversal = parse_choice("--traversal", args.text("--traversal", "robust"), parse_traversal);
  c.quiet = args.flag("--quiet");
  c.verbose = args.flag("--verbose");
  if (c.quiet && c.verbose) throw UsageError("--quiet and --verbose exclude each other");
  return c;
}

uint64_t count_flag(const cli::Args& args, const std::string& flag, uint64_t fallback, uint64_t lo,
                    uint64_t hi) {
  auto v = args.get(flag);
  if (!v) return fallback;
  try {
    return parse_count(*v, lo, hi);
  } catch (const std::invalid_argument& e) {
    throw UsageError(flag + ": " + e.what());
  }
}

int max_depth_flag(const cli::Args& args) {
  const long long d = args.integer("--max-depth", -1, -1, kMaxPathDepth);
  if (d == 0)
    throw UsageError("--max-depth: expected -1 (no limit) or 1.." + std::to_string(kMaxPathDepth) +
                     ", got '0'");
  return d == -1 ? kMaxPathDepth : static_cast<int>(d);
}

}  // namespace caustic::app
