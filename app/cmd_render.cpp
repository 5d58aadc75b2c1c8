// caustic render: flags into RenderOptions, then load, plan, render, write.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "app/common.h"
#include "app/farm.h"
#include "core/image_io.h"
#include "core/partial.h"
#include "passes/estimators.h"
#include "passes/pass.h"
#include "passes/strategy_images.h"

namespace caustic::app {

using cli::UsageError;

namespace {

FilmLayers parse_layers(const std::string& list) {
  FilmLayers l;
  struct Name {
    const char* name;
    bool FilmLayers::*layer;
  };
  static constexpr Name kNames[] = {
      {"albedo", &FilmLayers::albedo},   {"normal", &FilmLayers::normal},
      {"depth", &FilmLayers::depth},     {"variance", &FilmLayers::variance},
      {"direct", &FilmLayers::direct},   {"specular", &FilmLayers::specular},
      {"caustic", &FilmLayers::caustic}, {"indirect", &FilmLayers::indirect},
      {"cache", &FilmLayers::cache}};
  size_t start = 0;
  for (;;) {
    const size_t end = list.find(',', start);
    const std::string item =
        list.substr(start, end == std::string::npos ? std::string::npos : end - start);
    bool known = false;
    for (const Name& n : kNames)
      if (item == n.name) l.*n.layer = known = true;
    if (!known)
      throw UsageError("--aov: unknown layer '" + item +
                       "' (expected albedo, normal, depth, variance, direct, specular, caustic, "
                       "indirect, cache)");
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return l;
}

/// Usage error unless --method is `method` when any of `flags` is given.
void only_for(const cli::Args& args, Method method, Method chosen,
              std::initializer_list<const char*> flags) {
  for (const char* f : flags)
    if (args.has(f) && chosen != method)
      throw UsageError(std::string(f) + " applies to --method " + std::string(method_name(method)) +
                       " only");
}

/// The flags of bdpt, vcm, mlt and distribution (each method's own), validated.
void parse_solver_options(const cli::Args& args, RenderOptions& opt) {
  const Method m = opt.method;
  only_for(args, Method::Bdpt, m, {"--strategy-images"});
  only_for(args, Method::Vcm, m, {"--vcm-mode", "--merge-radius"});
  only_for(args, Method::Mlt, m,
           {"--large-step-probability", "--mutation-sigma", "--chains", "--bootstrap"});
  only_for(args, Method::Distribution, m, {"--branching", "--force"});
  opt.bdpt.strategy_images = args.has("--strategy-images");
  opt.vcm.mode = parse_choice("--vcm-mode", args.text("--vcm-mode", "vcm"), parse_vcm_mode);
  opt.vcm.radius = static_cast<float>(args.real("--merge-radius", 0, 1e-9, 1e9));
  opt.mlt.large_step_probability = static_cast<float>(
      args.real("--large-step-probability", opt.mlt.large_step_probability, 0, 1));
  opt.mlt.mutation_sigma =
      static_cast<float>(args.real("--mutation-sigma", opt.mlt.mutation_sigma, 1e-6, 1 - 1e-6));
  opt.mlt.chains = static_cast<uint32_t>(count_flag(args, "--chains", opt.mlt.chains, 1, 1u << 24));
  opt.mlt.bootstrap =
      static_cast<uint32_t>(count_flag(args, "--bootstrap", opt.mlt.bootstrap, 1, 1u << 28));
  opt.distribution.branching =
      static_cast<uint32_t>(args.integer("--branching", opt.distribution.branching, 1, 1024));
  opt.distribution.force = args.flag("--force");
  if (m == Method::Distribution && args.get("--max-depth") == std::optional<std::string>("-1"))
    throw UsageError(
        "--max-depth -1: distribution ray tracing needs a finite depth (no roulette "
        "ends its rays)");
}

/// --spp, --time, --passes and --alpha.
void parse_sample_flags(const cli::Args& args, RenderOptions& o) {
  o.spp = static_cast<uint32_t>(count_flag(args, "--spp", o.spp, 1, 10000000));
  o.time_budget = args.real("--time", 0, 1e-3, 1e7);
  o.passes = static_cast<uint32_t>(count_flag(args, "--passes", o.passes, 1, 1000000));
  if (auto a = args.get("--alpha")) {
    o.alpha = args.real("--alpha", o.alpha, 0, 1);
    if (!(o.alpha > 0)) throw UsageError("--alpha: expected a number in (0, 1], got '" + *a + "'");
  }
  if (args.has("--passes") && !renders_in_passes(o.method))
    throw UsageError("--passes applies to --method pm, pm-direct and sppm only");
  if (args.has("--alpha") && !renders_in_passes(o.method) && o.method != Method::Vcm)
    throw UsageError("--alpha applies to --method pm, pm-direct, sppm and vcm only");
}

/// The path flags: depths, termination and strategy (the last two path only).
void parse_path_flags(const cli::Args& args, RenderOptions& o) {
  o.max_depth = max_depth_flag(args);
  o.rr_depth = static_cast<int>(args.integer("--rr-depth", o.rr_depth, 1, kMaxPathDepth));
  o.termination =
      parse_choice("--termination", args.text("--termination", "rr"), parse_termination);
  o.fractional_threshold = static_cast<float>(
      args.real("--fractional-threshold", o.fractional_threshold, 1e-9, 1 - 1e-6));
  o.strategy = parse_choice("--strategy", args.text("--strategy", "mis"), parse_strategy);
  if ((args.has("--termination") || args.has("--strategy") || args.has("--fractional-threshold")) &&
      o.method != Method::Path)
    throw UsageError(
        "--termination, --fractional-threshold and --strategy apply to --method path only");
  if (args.has("--fractional-threshold") && o.termination != Termination::Fractional)
    throw UsageError("--fractional-threshold needs --termination fractional");
}

/// --aov (its photon-mapping components need a method that has them).
void parse_aov_flag(const cli::Args& args, RenderOptions& o) {
  if (auto aov = args.get("--aov")) o.layers = parse_layers(*aov);
  const bool photon_mapping = uses_photon_maps(o.method);
  if (o.layers.any_component() && (!photon_mapping || o.method == Method::Sppm))
    throw UsageError(
        "--aov: direct, specular, caustic, indirect and cache need --method pm, pm-direct or "
        "lightmap");
}

/// The method, its sampling and its path flags.
RenderOptions parse_render_options(const cli::Args& args, const CommonOptions& common) {
  RenderOptions opt;
  opt.method = parse_choice("--method", args.text("--method", std::string(method_name(opt.method))),
                            parse_method);
  opt.sampler = common.sampler;
  opt.seed = common.seed;
  opt.quiet = common.quiet;
  parse_sample_flags(args, opt);
  parse_path_flags(args, opt);
  parse_aov_flag(args, opt);
  opt.pm = parse_pm_options(args);
  // Under --time, progressive pm sizes the passes whose counts were not given (pass_size.h).
  opt.budget_sized = {!args.has("--photons"), !args.has("--caustic-photons"), !args.has("--spp")};
  if (args.has("--gather-source") && opt.method != Method::Pm)
    throw UsageError("--gather-source applies to --method pm only");
  reject_radiosity_flags(args, opt.method == Method::Radiosity, "--method radiosity");
  if (opt.method == Method::Radiosity) opt.radiosity = parse_radiosity_options(args);
  parse_solver_options(args, opt);
  parse_partial_flags(args, opt);  // --crop, --sample-range (docs/farm.md)
  return opt;
}

/// bdpt's strategy images into `dir` (created): s<S>-t<T>.exr, s<S>-t<T>-weighted.exr and the
/// contact sheet strategies.png.
void write_strategy_images(const std::string& dir, const std::vector<StrategyImage>& images) {
  std::filesystem::create_directories(dir);
  for (const StrategyImage& s : images) {
    const std::string stem = dir + "/s" + std::to_string(s.s) + "-t" + std::to_string(s.t);
    write_exr(stem + ".exr", s.unweighted);
    write_exr(stem + "-weighted.exr", s.weighted);
  }
  write_png(dir + "/strategies.png", strategy_contact_sheet(images));
}

/// The image's metadata: what made it (output_metadata) and the render's own figures.
std::vector<std::pair<std::string, std::string>> render_metadata(
    const std::vector<std::string>& argv, const CommonOptions& common, const RenderOptions& opt,
    const RenderResult& result) {
  auto meta = output_metadata("render", argv, common);
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%.4g", result.stats.seconds("render"));
  std::string passes;
  const nlohmann::json times = result.stats.to_json()["pass_seconds"];
  for (const auto& [name, s] : times.items()) {
    char b[160];
    std::snprintf(b, sizeof b, "%s%s %.3f s", passes.empty() ? "" : "; ", name.c_str(),
                  s.get<double>());
    passes += b;
  }
  meta.insert(meta.end(), {{"caustic:method", std::string(method_name(opt.method))},
                           {"caustic:spp", std::to_string(result.samples_per_pixel)},
                           {"caustic:passes", passes},
                           {"caustic:render_seconds", seconds}});
  for (const char* key : {"pm.passes", "sppm.passes"})  // progressive photon mapping
    if (auto n = result.stats.value(key))
      meta.emplace_back("caustic:photon_passes", std::to_string(static_cast<uint64_t>(*n)));
  return meta;
}

}  // namespace

std::vector<std::string_view> render_flag_names() {
  return join(
      {{"--output", "--method", "--spp", "--time", "--passes", "--alpha", "--max-depth",
        "--rr-depth", "--termination", "--fractional-threshold", "--strategy", "--texture-filter"},
       common_flag_names(),
       {"--preview", "--stats", "--aov"},
       {"--strategy-images", "--vcm-mode", "--merge-radius", "--large-step-probability",
        "--mutation-sigma", "--chains", "--bootstrap", "--branching", "--force"},
       pm_flag_names(),
       map_mode_flag_names(),
       lightmap_flag_names(),
       radiosity_flag_names(),
       {"--crop", "--sample-range", "--pass-range", "--load-maps"}});
}

RenderRequest parse_render(const cli::Args& args) {
  RenderRequest r;
  r.common = parse_common(args);
  r.options = parse_render_options(args, r.common);
  r.map_modes = parse_map_modes(args, r.options.method);
  if (r.map_modes.lightmaps == Mode::Off && r.options.pm.gather_source == GatherSource::Lightmap)
    throw UsageError("--lightmaps off: --gather-source lightmap reads the lightmaps");
  r.output = args.text("--output", "render.exr");
  check_image_destination("--output", r.output);
  if (std::filesystem::path(r.output).extension() != ".exr" && args.has("--aov"))
    throw UsageError("--aov: layers need an OpenEXR output (-o OUT.exr), not '" + r.output + "'");
  if (std::filesystem::path(r.output).extension() != ".exr" && r.options.partial())
    throw UsageError(
        "--crop/--sample-range/--pass-range: a partial render is an OpenEXR file (-o PART.exr), "
        "not '" +
        r.output + "'");
  r.preview = args.get("--preview");
  if (r.preview) check_writable_destination("--preview", *r.preview, ".png");
  r.stats = args.get("--stats");
  if (r.stats) check_writable_destination("--stats", *r.stats, ".json");
  r.strategy_images = args.get("--strategy-images");
  if (r.strategy_images) check_output_folder("--strategy-images", *r.strategy_images);
  const std::string filter = args.text("--texture-filter", "footprint");
  if (filter != "footprint" && filter != "bilinear")
    throw UsageError("--texture-filter: expected footprint or bilinear, got '" + filter + "'");
  r.footprint_textures = filter == "footprint";
  return r;
}

int cmd_render(const std::vector<std::string>& argv) {
  const auto specs = command_flags("render", render_flag_names());
  cli::Args args(specs, argv, 1);
  if (args.flag("--help")) {
    std::fputs(cli::format_help(
                   "caustic render [SCENE] [options]",
                   "Renders SCENE (default: the shipped Cornell box) into an image: OpenEXR by "
                   "default, any\nformat OpenImageIO writes by the extension of -o.",
                   specs)
                   .c_str(),
               stdout);
    return 0;
  }
  const RenderRequest request = parse_render(args);
  const CommonOptions& common = request.common;
  RenderOptions opt = request.options;
  const MapModes& map_modes = request.map_modes;
  const std::string& output = request.output;
  const auto& preview = request.preview;
  const auto& stats_path = request.stats;
  const auto& strategy_dir = request.strategy_images;

  LoadedScene loaded = load_scene(common);
  try {  // before any work: an image too large for this machine fails at once
    Film::check_memory(loaded.size.width, loaded.size.height, opt.layers);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  if (request.footprint_textures)
    loaded.scene->filter_textures(loaded.camera, loaded.size.height, opt.spp);
  const Scene& scene = *loaded.scene;
  if (opt.method == Method::Radiosity) require_diffuse_surface(scene, common.scene);
  check_crop(opt, loaded.size.width, loaded.size.height);
  load_maps_flag(args, scene, opt);
  if (scene.lights().empty())
    std::fprintf(stderr,
                 "caustic: warning: %s: the scene has no light of non-zero power; the image "
                 "will be black\n",
                 common.scene.c_str());

  ThreadLimit threads(common.threads);
  PerspectiveCamera camera(loaded.camera, loaded.size.width, loaded.size.height);
  if (opt.method == Method::Distribution) try {
      check_distribution_cost(opt, camera.width(), camera.height());
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  Stats plan_stats;
  try {
    plan_maps(scene, camera, opt, map_modes, plan_stats);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  check_loaded_maps(args.text("--load-maps", ""), opt);
  RenderResult result = render(scene, camera, opt);
  result.stats.merge(plan_stats);
  result.stats.add_seconds("load", loaded.seconds);
  result.stats.add_text("scene", common.scene);
  result.stats.add_text("traversal", std::string(traversal_name(common.traversal)));
  result.stats.add("triangles", static_cast<double>(scene.triangles().size()), "triangles");
  result.stats.add("lights", static_cast<double>(scene.lights().lights().size()), "lights");

  Timer write_timer;
  Image image = result.film.develop();
  if (opt.partial()) {  // a part of a split render: what caustic merge needs (core/partial.h)
    write_partial_exr(output, result.film,
                      partial_info(args, scene, opt, loaded.size.width, loaded.size.height,
                                   result.film.splat_paths()));
  } else {
    image.metadata = render_metadata(argv, common, opt, result);
    write_image(output, image);
  }
  if (preview) write_png(*preview, image);
  if (strategy_dir) write_strategy_images(*strategy_dir, result.strategies);
  result.stats.add_seconds("write", write_timer.seconds());
  result.stats.add_text("output", output);
  report(common, result.stats,
         {render_summary(result.stats), "wrote " + output +
                                            (preview ? " and " + *preview : std::string()) +
                                            (stats_path ? " and " + *stats_path : std::string())});
  if (stats_path) result.stats.write_json(*stats_path);
  return 0;
}

}  // namespace caustic::app
